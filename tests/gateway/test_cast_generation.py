"""A story with several characters through the real pipeline (gateway.pipeline.cast).

Until the story parser gives casts, the CastPlans are built here from single-character plans
(the real scheduler, from two starts), as the cast planner's output would be: on the open
floor two walkers whose paths cross at the same moment, and in the park two characters of
their own styles.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from gateway.encoders.cast import cast_bvh_files, cast_message_texts, cast_result
from gateway.errors import GatewayError
from gateway.pipeline.cast import CastGeneration, CastGenerator, CharacterRun, generate_cast, member_seed
from gateway.pipeline.cast_spacing import clip_overlaps, hip_distances
from motioncore.bvh import read_bvh
from proto.v1.cast import MIN_HIP_SEPARATION_M, CastMember, CastPlan
from proto.v1.gateway import CastMessage, CastResult, DoneMessage, GenerateRequest, PickMessage, PlanMessage
from proto.v1.open_floor import open_floor_scene
from proto.v1.plan_input import PlanInput
from proto.v1.retrieval import BusyClip


def _method(pipeline) -> str:
    return "pmt" if "pmt" in pipeline.stages.blender._blender.models else "inertialization"


def _planned(pipeline, scene, position, facing, *, story=None, segments=None):
    here = scene.model_copy(update={"start": scene.start.model_copy(update={"position": position, "facing": facing})})
    if story is not None:
        return pipeline.stages.scheduler.plan(story, here, "rules", pipeline.vocabulary())
    return pipeline.stages.scheduler.plan_input(PlanInput(segments=segments), here, pipeline.vocabulary())


def _cast(scene: str, **plans) -> CastPlan:
    members = [CastMember(name=name, plan=plan) for name, plan in plans.items()]
    return CastPlan(scene=scene, duration_s=max(m.plan.duration_s for m in members), backend="rules",
                    characters=members)


@pytest.fixture(scope="module")
def crossing(real_pipeline) -> CastPlan:
    """Two walkers 5 m from a crossing, at the same speed: their hips meet there unless one waits."""
    floor = open_floor_scene()
    anna = _planned(real_pipeline, floor, [-5.0, 0.0], 90.0, segments=[
        {"kind": "locomotion", "target": [5.0, 0.0]}, {"kind": "action", "action": "wave-right-hand"}])
    ben = _planned(real_pipeline, floor, [0.0, -5.0], 0.0, segments=[
        {"kind": "locomotion", "target": [0.0, 5.0]}, {"kind": "action", "action": "bow"}])
    return _cast("open-floor", Anna=anna, Ben=ben)


@pytest.fixture(scope="module")
def request_(real_pipeline) -> GenerateRequest:
    return GenerateRequest(story="Anna walks east and waves; Ben walks north and bows.", seed=3,
                           blend_method=_method(real_pipeline), format="json")


@pytest.fixture(scope="module")
def crossed(real_pipeline, crossing, request_):
    return generate_cast(real_pipeline, request_, crossing)


def test_hips_stay_apart_at_every_frame_because_one_waits(real_pipeline, crossing, crossed) -> None:
    anna, ben = crossed.runs
    first = hip_distances(anna.root_xz(), ben.root_xz())
    assert first.min() >= MIN_HIP_SEPARATION_M
    assert crossed.spacing.close_frames == 0 and crossed.spacing.min_hip_distance_m >= MIN_HIP_SEPARATION_M
    waited = [r for r in crossed.runs
              if any(s.action == "stand" and "waits" in (s.source or "") for s in r.plan.segments)]
    assert len(waited) == 1 and any("waits" in w and "to let" in w for w in crossed.warnings)
    assert crossed.regenerations >= 1
    for run in crossed.runs:  # each keeps the single-story guarantees the pipeline reports
        arrivals = [t for t in run.done.timeline if t.arrived is not None]
        assert arrivals and all(t.arrived for t in arrivals), run.name
        assert run.done.metrics.foot_sliding_mps < 0.2 and run.done.metrics.trajectory_error_m < 0.2


def test_the_first_pass_alone_would_have_collided(real_pipeline, crossing, request_) -> None:
    """The same characters generated one by one, unchecked: the crossing is a collision."""
    tracks = []
    for i, member in enumerate(crossing.characters):
        request = request_.model_copy(update={"seed": member_seed(request_.seed, i)})
        with real_pipeline.start(request, plan=member.plan) as generation:
            chunks = [p for k, p in generation.events() if k == "frames"]
        tracks.append(np.concatenate([c.root_positions[:, [0, 2]] for c in chunks]))
    assert hip_distances(*tracks).min() < MIN_HIP_SEPARATION_M


def test_no_clip_plays_for_two_characters_at_once_and_output_is_seeded(real_pipeline, crossing, crossed,
                                                                        request_) -> None:
    anna, ben = crossed.runs
    assert clip_overlaps(anna.picks, anna.plan, ben.picks, ben.plan) == []
    assert (anna.seed, ben.seed) == (request_.seed, member_seed(request_.seed, 1)) and anna.seed != ben.seed
    again = generate_cast(real_pipeline, request_, crossing, workers=1)  # one at a time: the same frames
    for a, b in zip(crossed.runs, again.runs, strict=True):
        assert [p.clip for p in a.picks] == [p.clip for p in b.picks]
        assert np.array_equal(a.root_xz(), b.root_xz())


def test_retrieval_excludes_busy_clips_over_their_frames(real_pipeline, crossing) -> None:
    matcher = real_pipeline.stages.retrieval.matcher
    plan = crossing.characters[0].plan
    free = list(matcher.match_plan(plan, seed=0))
    busy = [BusyClip(clip_id=p.clip.clip_id, start_frame=p.output_start_frame,
                     stop_frame=p.output_start_frame + p.nframes) for p in free if p.hold is None]
    other = list(matcher.match_plan(plan, seed=0, exclude=busy))
    for p in other:
        if p.hold is not None:
            continue
        clash = [b for b in busy if b.clip_id == p.clip.clip_id and b.start_frame < p.output_start_frame + p.nframes
                 and p.output_start_frame < b.stop_frame]
        assert not clash or any("another character plays clip" in w for w in p.warnings), p


def test_an_exclusion_from_a_segment_on_leaves_the_picks_before_it_alone(real_pipeline, crossing) -> None:
    matcher = real_pipeline.stages.retrieval.matcher
    plan = crossing.characters[0].plan
    free = list(matcher.match_plan(plan, seed=0))
    busy = [BusyClip(clip_id=p.clip.clip_id, start_frame=p.output_start_frame,
                     stop_frame=p.output_start_frame + p.nframes, start_segment=1) for p in free if p.hold is None]
    other = list(matcher.match_plan(plan, seed=0, exclude=busy))
    assert [p for p in other if p.segment_index == 0] == [p for p in free if p.segment_index == 0]
    for p in other:
        if p.segment_index >= 1 and p.hold is None:
            clash = [b for b in busy if b.clip_id == p.clip.clip_id and b.start_frame < p.output_start_frame + p.nframes
                     and p.output_start_frame < b.stop_frame]
            assert not clash or any("another character plays clip" in w for w in p.warnings), p
    everywhere = [b.model_copy(update={"start_segment": 0}) for b in busy]
    first = [p.clip for p in matcher.match_plan(plan, seed=0, exclude=everywhere) if p.segment_index == 0]
    assert first != [p.clip for p in free if p.segment_index == 0]


def test_json_and_stream_carry_every_character(real_pipeline, crossed, request_, tmp_path) -> None:
    generation = CastGeneration(real_pipeline, request_, crossed)
    result = CastResult.model_validate(cast_result(generation))
    assert [c.name for c in result.characters] == ["Anna", "Ben"]
    for c, run in zip(result.characters, crossed.runs, strict=True):
        assert c.nframes == len(c.frames) == run.nframes and c.picks and c.metrics == run.done.metrics
        assert [f.frame for f in c.frames] == list(range(c.nframes))
        assert c.plan == run.plan
    assert result.spacing.close_frames == 0 and result.nframes == max(c.nframes for c in result.characters)
    texts = list(cast_message_texts(CastGeneration(real_pipeline, request_, crossed)))
    kinds = [k for k, _ in texts]
    assert kinds[0] == "cast" and kinds[1:3] == ["plan", "plan"] and kinds[-2:] == ["done", "done"]
    CastMessage.model_validate_json(texts[0][1])
    frames: dict[str, list[int]] = {"Anna": [], "Ben": []}
    for kind, text in texts[1:]:
        message = json.loads(text)
        assert message["character"] in frames, kind
        model = {"plan": PlanMessage, "pick": PickMessage, "done": DoneMessage}.get(kind)
        if model is not None:
            assert model.model_validate(message).character == message["character"]
        if kind == "frames":
            frames[message["character"]] += [f["frame"] for f in message["frames"]]
    for run in crossed.runs:
        assert frames[run.name] == list(range(run.nframes))
    paths = cast_bvh_files(generation, tmp_path / "out.bvh")
    assert [p.name for p in paths] == ["out.Anna.bvh", "out.Ben.bvh"]
    for path, run in zip(paths, crossed.runs, strict=True):
        assert read_bvh(path).motion.shape[0] == run.nframes


def test_a_cast_in_a_format_of_one_skeleton_is_a_422_naming_format(real_pipeline, crossing, request_) -> None:
    with pytest.raises(GatewayError) as err:
        real_pipeline.start(request_.model_copy(update={"format": "bvh"}), plan=crossing)
    assert err.value.status == 422 and err.value.field == "format" and "several" in str(err.value)


def test_each_character_its_own_style(real_pipeline, request_) -> None:
    park = real_pipeline.scenes.get("park")
    old = _planned(real_pipeline, park, [-3.0, -12.0], 0.0, story="He walks to the bench like an old man.")
    child = _planned(real_pipeline, park, [3.0, -12.0], 0.0, story="She runs happily to the fountain.")
    cast = _cast("park", **{"the old man": old, "a child": child})
    outcome = generate_cast(real_pipeline, request_, cast)
    styles = {r.name: {s.style for s in r.plan.segments if s.kind == "locomotion"} for r in outcome.runs}
    assert styles == {"the old man": {"old"}, "a child": {"happy"}}
    clips = [{p.clip.clip_id for p in r.picks if p.hold is None} for r in outcome.runs]
    assert not clips[0] & clips[1]  # styles of their own: no take in common
    assert outcome.spacing.close_frames == 0


def test_cast_stream_messages_validate_against_the_asyncapi(real_pipeline, crossed, request_) -> None:
    from gateway.asyncapi import asyncapi_document
    from tests.clients.test_stream_contract import payload_validator

    doc = asyncapi_document("StoryMotion", "test")
    by_kind = {"cast": "CastMessage", "plan": "PlanMessage", "pick": "PickMessage", "frames": "FramesMessage",
               "done": "DoneMessage"}
    validators = {k: payload_validator(doc, name) for k, name in by_kind.items()}
    seen = set()
    for kind, text in cast_message_texts(CastGeneration(real_pipeline, request_, crossed)):
        message = json.loads(text)
        errors = [e.message for e in validators[kind].iter_errors(message)]
        assert errors == [], (kind, errors[:3])
        seen.add(kind)
    assert seen == set(by_kind)


@pytest.fixture(scope="module")
def late_crossing(real_pipeline) -> CastPlan:
    """Each walks a little first, in a style of its own (no take in common), then 10 m across the
    other's path: they would meet at the crossing on their second walks, so a wait goes before
    segment 1."""
    floor = open_floor_scene()
    anna = _planned(real_pipeline, floor, [-7.0, 0.0], 90.0, segments=[
        {"kind": "locomotion", "target": [-5.0, 0.0], "style": "happy"}, {"kind": "locomotion", "target": [5.0, 0.0]},
        {"kind": "action", "action": "wave-right-hand"}])
    ben = _planned(real_pipeline, floor, [0.0, -6.1], 0.0, segments=[
        {"kind": "locomotion", "target": [0.0, -5.0], "style": "old"}, {"kind": "locomotion", "target": [0.0, 5.0]},
        {"kind": "action", "action": "bow"}])
    return _cast("open-floor", Anna=anna, Ben=ben)


def test_a_wait_regenerates_only_the_tail_from_its_segment(real_pipeline, late_crossing, request_) -> None:
    """The yielder goes on from its checkpoint at the segment the wait goes before: its frames
    before the restart are the run's before it, bit for bit, and fewer frames are made again
    than whole regenerations make, with the same outcome for the spacing."""
    retakes: list[tuple[CharacterRun, CharacterRun]] = []  # (the run before, the retake)

    class Watched(CastGenerator):
        def run(self, index, plan, busy=None, **how):
            made = super().run(index, plan, busy, **how)
            if made.retaken_from is not None:
                retakes.append((how["previous"], made))
            return made

    outcome = Watched(real_pipeline, request_, late_crossing).generate()
    assert outcome.spacing.close_frames == 0 and outcome.regenerations >= 1
    waits = [(b, r) for b, r in retakes if r.retaken_from == 1 and r.plan.segments[1].action == "stand"]
    assert waits and "waits" in (waits[0][1].plan.segments[1].source or ""), outcome.warnings
    for before, run in retakes:  # a wait's, or a segment's clips matched again
        assert 0 < run.made_from_frame < run.nframes
        mine = np.concatenate([c.root_positions for c in run.chunks])
        first = np.concatenate([c.root_positions for c in before.chunks])
        cut = run.made_from_frame
        assert np.array_equal(mine[:cut], first[:cut])
        k = run.retaken_from
        kept = [p.clip for p in before.picks if p.segment_index < k]
        assert [p.clip for p in run.picks if p.segment_index < k] == kept
        assert sum(c.nframes for c in run.chunks) == run.nframes == run.done.nframes
        assert run.done.from_frame == 0 and run.done.changed_segment is None
    before, run = waits[0]  # the wait changes the frames from the restart on
    cut = run.made_from_frame
    assert not np.array_equal(np.concatenate([c.root_positions for c in run.chunks])[cut:cut + 60],
                              np.concatenate([c.root_positions for c in before.chunks])[cut:cut + 60])
    whole = generate_cast(real_pipeline, request_, late_crossing, retakes=False)
    assert whole.spacing.close_frames == 0 and whole.regenerations == outcome.regenerations
    assert outcome.regenerated_frames < whole.regenerated_frames
    # regenerated whole (as stages that cannot resume do), each character is its retake, bit for bit
    for retaken, regenerated in zip(outcome.runs, whole.runs, strict=True):
        assert [p.clip for p in retaken.picks] == [p.clip for p in regenerated.picks]
        for field in ("root_positions", "rotations"):
            assert np.array_equal(np.concatenate([getattr(c, field) for c in retaken.chunks]),
                                  np.concatenate([getattr(c, field) for c in regenerated.chunks])), field


class Unordered(CastGenerator):
    """A first pass that walks every character alone, avoiding no one's clips: the checks then
    find the clips shared at once and match the later character again (the path a wait's
    regeneration can still take), from the segment that plays it."""

    def _first_pass(self, index, plan):
        done = self._matched[index]
        run = self.run(index, plan)
        done.set_result(run.picks)
        return run


WHILE_THEN = ("Anna walks to the kiosk while Ben walks to the playground. Then Anna runs to the statue and Ben runs "
              "to the bench.")


def test_characters_are_matched_in_order_so_no_clip_is_shared_and_none_is_made_again(real_pipeline) -> None:
    """Walked alone, Ben's second walk plays a clip Anna plays at once; matched after her, avoiding
    her clips over the frames she plays them, he never does, and nobody is generated twice."""
    from gateway.validation import check_request

    for story in (WHILE_THEN, "Anna walks to the kiosk. Ben follows her."):
        request = GenerateRequest(story=story, scene_name="park", seed=0, blend_method=_method(real_pipeline),
                                  format="json")
        cast = check_request(real_pipeline, request).plan
        alone = Unordered(real_pipeline, request, cast).generate()
        assert alone.regenerations >= 1, story  # the shared clip the order avoids
        ordered = generate_cast(real_pipeline, request, cast)
        anna, ben = ordered.runs
        assert ordered.regenerations == 0 and ordered.regenerated_frames == 0, story
        assert clip_overlaps(anna.picks, anna.plan, ben.picks, ben.plan) == []
        assert not anna.busy and ben.busy  # Ben was told Anna's clips; Anna, the first, nobody's
        assert all(b.start_segment == 0 and b.stop_segment is None for b in ben.exclusions)
        # Anna walks exactly as alone: the first character avoids nothing
        assert [p.clip for p in anna.picks] == [p.clip for p in alone.runs[0].picks]


def test_a_regeneration_from_a_later_segment_gives_the_same_frames_retaken_or_whole(real_pipeline) -> None:
    """Ben's second walk first plays a clip Anna plays at once (a first pass that avoids nothing):
    he is matched again from that segment. Retaken from his checkpoint there (embedded stages) or
    generated whole (stages that cannot resume), he plays the same picks and frames, bit for bit."""
    from gateway.validation import check_request

    request = GenerateRequest(story=WHILE_THEN, scene_name="park", seed=0, blend_method=_method(real_pipeline),
                              format="json")
    cast = check_request(real_pipeline, request).plan
    retaken = Unordered(real_pipeline, request, cast).generate()
    whole = Unordered(real_pipeline, request, cast, retakes=False).generate()
    assert retaken.regenerations == whole.regenerations >= 1
    assert any(r.retaken_from for r in retaken.runs) and not any(r.retaken_from for r in whole.runs)
    for a, b in zip(retaken.runs, whole.runs, strict=True):
        assert [p.clip for p in a.picks] == [p.clip for p in b.picks], a.name
        for field in ("root_positions", "rotations"):
            assert np.array_equal(np.concatenate([getattr(c, field) for c in a.chunks]),
                                  np.concatenate([getattr(c, field) for c in b.chunks])), (a.name, field)


def test_a_character_whose_walk_fails_stops_the_ones_that_wait_for_it(real_pipeline, crossing, request_) -> None:
    """The later characters wait for the earlier ones' walks: when one fails, they stop with its error."""
    from gateway.errors import StageFailed

    started: list[int] = []

    class Failing(CastGenerator):
        def run(self, index, plan, busy=None, **how):
            started.append(index)
            if index == 0:
                raise StageFailed("retrieval went away")
            return super().run(index, plan, busy, **how)

    with pytest.raises(StageFailed, match="went away"):
        Failing(real_pipeline, request_, crossing).generate()
    assert started == [0]  # Ben never walked: his walk would have avoided Anna's clips


def test_a_story_that_crosses_twice_keeps_hips_apart(real_pipeline, request_) -> None:
    """Two walkers crossing at the origin there and back, Ben turning back sooner: a wait for the
    first crossing moves his second one, and both stay clear."""
    floor = open_floor_scene()
    anna = _planned(real_pipeline, floor, [-5.0, 0.0], 90.0, segments=[
        {"kind": "locomotion", "target": [5.0, 0.0]}, {"kind": "locomotion", "target": [-5.0, 0.0]}])
    ben = _planned(real_pipeline, floor, [0.0, -5.0], 0.0, segments=[
        {"kind": "locomotion", "target": [0.0, 3.8]}, {"kind": "locomotion", "target": [0.0, -5.0]}])
    outcome = generate_cast(real_pipeline, request_, _cast("open-floor", Anna=anna, Ben=ben))
    assert outcome.spacing.close_frames == 0 and outcome.spacing.min_hip_distance_m >= MIN_HIP_SEPARATION_M
    waits = [s for r in outcome.runs for s in r.plan.segments if s.action == "stand" and "waits" in (s.source or "")]
    assert waits and outcome.regenerations >= len(waits)
    assert not any("no wait of either" in w for w in outcome.warnings)
