"""The streaming blender: frame counts, continuity, order, batching."""

from __future__ import annotations

import numpy as np
import pytest

from motioncore.skeleton import forward_kinematics
from proto.v1.blend import BlendSegment
from proto.v1.common import ClipRef
from services.blender.domain import Blender, BlendError, method_names
from services.blender.domain.transitions import clip_budget, split_transition
from tests.blender.conftest import tiny_model


def _blender(db, settings) -> Blender:
    return Blender(
        db,
        tiny_model("pmt"),
        settings,
        {"pmt_no_pg": tiny_model("no_pg", 1), "pmt_no_pg_no_dam": tiny_model("no_pg_no_dam", 2)},
    )


def _segments(db, lengths=(40, 25, 60, 8, 50)):
    return [
        BlendSegment(
            clip=ClipRef(db_version=db.version, clip_id=i % db.nclips, start=3, stop=3 + n), segment_index=10 + i
        )
        for i, n in enumerate(lengths)
    ]


def test_transition_split_and_short_clip_budget():
    assert split_transition(10) == (5, 5) and split_transition(7) == (3, 4)
    assert clip_budget(100, 5, 5) == (5, 5)
    assert clip_budget(8, 5, 5) == (5, 1)  # keeps 2 original target frames
    assert clip_budget(2, 5, 5) == (0, 0)


@pytest.mark.parametrize("method", method_names())
def test_frame_count_and_segments_are_kept(synth_db, settings, method):
    blender = _blender(synth_db, settings)
    segs = _segments(synth_db)
    chunks = list(blender.blend_stream(segs, method, 12))
    total = sum(s.clip.stop - s.clip.start for s in segs)
    assert sum(c.nframes for c in chunks) == total
    assert [c.start_frame for c in chunks] == list(np.cumsum([0] + [c.nframes for c in chunks[:-1]]))
    seg_ids = np.concatenate([c.segment_ids for c in chunks])
    expected = np.concatenate([np.full(s.clip.stop - s.clip.start, s.segment_index) for s in segs])
    np.testing.assert_array_equal(seg_ids, expected)
    rot = np.concatenate([c.rotations for c in chunks])
    assert np.all(np.isfinite(rot)) and np.allclose(np.linalg.norm(rot, axis=-1), 1.0, atol=1e-4)


def _world_positions(db, chunks):
    rot = np.concatenate([c.rotations for c in chunks]).astype(np.float64)
    root = np.concatenate([c.root_positions for c in chunks]).astype(np.float64)
    return forward_kinematics(db.skeleton, rot, root)[0]


def test_transitions_remove_the_jump_at_junctions(synth_db, settings):
    blender = _blender(synth_db, settings)
    segs = _segments(synth_db, (40, 40, 40))
    starts = np.cumsum([0] + [s.clip.stop - s.clip.start for s in segs])[1:-1]
    cut = _blender(synth_db, settings.model_copy(update={"blender_boundary_transition_frames": 0}))
    raw = _world_positions(synth_db, list(cut.blend_stream(segs, "interpolation", 1)))  # 1 frame = almost a cut
    for method in ("interpolation", "inertialization", "pmt"):
        pos = _world_positions(synth_db, list(blender.blend_stream(segs, method, 20)))
        step = np.linalg.norm(np.diff(pos, axis=0), axis=-1).max(axis=-1)  # (T-1,) worst joint per frame
        for s in starts:
            around = step[s - 12 : s + 12].max()
            assert around < 0.5 * np.linalg.norm(raw[s] - raw[s - 1], axis=-1).max() + 0.05, method


def test_streaming_yields_each_part_as_soon_as_it_is_final(synth_db, settings):
    # The blend's own granularity; the foot lock holds back one frame more (test_foot_lock).
    blender = _blender(synth_db, settings.model_copy(update={"blender_foot_lock": False}))
    segs = _segments(synth_db, (40, 30, 50))
    consumed = []

    def picks():
        for s in segs:
            consumed.append(s.segment_index)
            yield s

    stream = blender.blend_stream(picks(), "pmt", 10)
    first = next(stream)
    assert consumed == [10] and first.start_frame == 0 and first.nframes == 35  # clip 0 up to its tail
    # clip 1 starts a new segment: clip 0 keeps 3 of its 5 reserved frames as captured, the
    # transition takes its last 2 (BOUNDARY_TAIL_FRAMES) and 8 of clip 1's head
    second = next(stream)
    assert consumed == [10, 11] and second.nframes == 3 and set(second.segment_ids) == {10}
    assert not second.synthesized.any()
    third = next(stream)
    assert third.nframes == 2 and set(third.segment_ids) == {10} and third.synthesized.all()
    rest = list(stream)
    assert sum(c.nframes for c in [first, second, third, *rest]) == 120


def test_stream_equals_batched_and_batched_equals_unbatched(synth_db, settings):
    blender = _blender(synth_db, settings)
    segs = _segments(synth_db, (40, 12, 60, 30))  # a short clip makes one junction depend on the last
    for method in ("pmt", "pmt_no_pg", "inertialization"):
        streamed = list(blender.blend_stream(segs, method, 16))
        batched = blender.blend_refs(segs, method, 16)
        a = np.concatenate([c.rotations for c in streamed])
        b = np.concatenate([c.rotations for c in batched])
        np.testing.assert_allclose(a, b, atol=1e-5)
        clips = [(c.segment_index, c.rotations, c.root) for c in (blender.materialise(s) for s in segs)]
        one = blender.blend_frames(clips, method, 16, batch=True)
        each = blender.blend_frames(clips, method, 16, batch=False)
        for x, y in zip(one, each, strict=True):
            np.testing.assert_allclose(x.rotations, y.rotations, atol=1e-5)
            np.testing.assert_allclose(x.root_positions, y.root_positions, atol=1e-5)


def test_bad_inputs_raise_blend_errors(synth_db, settings):
    blender = _blender(synth_db, settings)
    segs = _segments(synth_db, (40, 40))
    with pytest.raises(BlendError, match="transition_frames") as err:
        list(blender.blend_stream(segs, "pmt", 0))
    assert err.value.field == "transition_frames"
    with pytest.raises(BlendError):
        blender.blend_refs(segs, "pmt", blender.max_transition + 1)
    with pytest.raises(BlendError, match="unknown method"):
        blender.blend_refs(segs, "magic", 10)
    bad = [BlendSegment(clip=ClipRef(db_version=synth_db.version, clip_id=999, start=0, stop=10), segment_index=0)]
    with pytest.raises(BlendError, match="unknown clip") as err:
        blender.blend_refs(bad, "pmt", 10)
    assert err.value.type == "not_found" and err.value.status == 404
    rot = np.tile(np.array([1.0, 0, 0, 0]), (20, 21, 1))
    with pytest.raises(BlendError, match="21"):
        blender.blend_frames([(0, rot[:, :20], np.zeros((20, 3)))], "pmt", 10)
    nan_root = np.zeros((20, 3))
    nan_root[3, 1] = np.nan
    with pytest.raises(BlendError, match="NaN"):
        blender.blend_frames([(0, rot, nan_root)], "pmt", 10)


def test_baselines_only_blender_refuses_model_methods(synth_db, settings):
    blender = Blender(synth_db, None, settings)
    assert blender.methods == ["zero_velocity", "interpolation", "inertialization"]
    with pytest.raises(BlendError, match="checkpoint"):
        blender.blend_refs(_segments(synth_db, (30, 30)), "pmt", 10)


def test_frames_outside_a_physical_range_are_refused_naming_the_field(synth_db, settings):
    """A finite but absurd root (1e30 m) once came back from pmt as NaN frames."""
    blender = _blender(synth_db, settings)
    a, b = (synth_db.clip_motion(i, 0, 40) for i in (0, 1))
    far = b.root_positions.astype(np.float64) + np.array([1e30, 0.0, 0.0])
    for method in ("pmt", "interpolation"):
        with pytest.raises(BlendError, match="10000 m") as err:
            blender.blend_frames([(0, a.rotations, a.root_positions), (1, b.rotations, far)], method, 10)
        assert err.value.field == "clips[1].root_positions" and err.value.status == 422
    # rotations: a rounding error is renormalised, anything else is not a rotation
    rot = np.asarray(a.rotations, dtype=np.float64).copy()
    rot[5, 3] *= 1.0005
    out = blender.blend_frames([(0, rot, a.root_positions)], "pmt", 10)[0]
    assert np.allclose(np.linalg.norm(out.rotations, axis=-1), 1.0, atol=1e-5)
    assert rot[5, 3, 0] == np.asarray(a.rotations, dtype=np.float64)[5, 3, 0] * 1.0005  # the input is untouched
    rot[5, 3] *= 1.01
    with pytest.raises(BlendError, match="unit quaternions") as err:
        blender.blend_frames([(0, rot, a.root_positions)], "pmt", 10)
    assert err.value.field == "clips[0].rotations"
    # clip references: their ground transforms are checked the same way
    segs = _segments(synth_db, (40, 40))
    far_ref = segs[1].model_copy(update={"clip": segs[1].clip.model_copy(update={"translation_m": (1e30, 0.0)})})
    with pytest.raises(BlendError) as err:
        blender.blend_refs([segs[0], far_ref], "pmt", 10)
    assert err.value.field == "segments[1].clip.translation_m"
    spun = segs[0].model_copy(update={"clip": segs[0].clip.model_copy(update={"rotation_deg": float("inf")})})
    with pytest.raises(BlendError) as err:
        list(blender.blend_stream([spun], "pmt", 10))
    assert err.value.field == "segments[0].clip.rotation_deg"


def test_pmt_output_is_finite_up_to_the_position_limit(synth_db, settings):
    blender = _blender(synth_db, settings)
    a, b = (synth_db.clip_motion(i, 0, 40) for i in (0, 1))
    far = b.root_positions.astype(np.float64) + np.array([9_000.0, 0.0, -9_000.0])
    for method in ("pmt", "inertialization"):
        chunks = blender.blend_frames([(0, a.rotations, a.root_positions), (1, b.rotations, far)], method, 10)
        assert all(np.isfinite(c.rotations).all() and np.isfinite(c.root_positions).all() for c in chunks)


def test_a_new_segment_takes_most_of_the_transition_and_the_last_one_ends_nearly_as_captured(synth_db, settings):
    blender = _blender(synth_db, settings)
    blender.foot_lock = False  # compare raw frames
    refs = [ClipRef(db_version=synth_db.version, clip_id=i, start=3, stop=43) for i in (0, 1)]
    raw_first = blender.materialise(BlendSegment(clip=refs[0], segment_index=0))
    for method in ("inertialization", "pmt"):
        within = list(blender.blend_stream([BlendSegment(clip=r, segment_index=0) for r in refs], method, 10))
        across = list(
            blender.blend_stream([BlendSegment(clip=r, segment_index=i) for i, r in enumerate(refs)], method, 10)
        )
        syn_within = np.concatenate([c.synthesized for c in within])
        syn_across = np.concatenate([c.synthesized for c in across])
        # one segment: 5 frames of each clip; a new segment: 2 from the segment before, 8 from
        # the new clip (a walk into a walk: the request's length, test below)
        assert np.flatnonzero(syn_within).tolist() == list(range(35, 45))
        assert np.flatnonzero(syn_across).tolist() == list(range(38, 48))
        root = np.concatenate([c.root_positions for c in across])
        np.testing.assert_allclose(root[:38], raw_first.root[:38], atol=1e-5)  # the segment ends nearly as captured


def test_the_boundary_transition_is_longer_from_a_still_clip_into_one_that_moves(synth_db, settings):
    a, b = (synth_db.clip_motion(i, 0, 40) for i in (0, 1))
    still_a = np.repeat(a.root_positions[:1], 40, axis=0)  # a gesture in place
    still_b = np.repeat(b.root_positions[:1], 40, axis=0)
    moving_a, moving_b = a.root_positions, b.root_positions  # walks (the synthetic clips travel 1 m/s)

    def synthesized(blender, root_a, root_b, requested: int) -> int:
        clips = [(0, a.rotations, root_a), (1, b.rotations, root_b)]
        batched = np.concatenate([c.synthesized for c in blender.blend_frames(clips, "inertialization", requested)])
        one_by_one = np.concatenate([c.synthesized for c in blender.blend_frames(clips, "inertialization", requested,
                                                                                batch=False)])
        np.testing.assert_array_equal(one_by_one, batched)
        return int(batched.sum())

    blender = _blender(synth_db, settings)
    blender.foot_lock = False
    assert settings.blender_boundary_transition_frames == 14 and blender.boundary_frames(10) == 14
    assert synthesized(blender, still_a, moving_b, 10) == 14  # a gesture into a walk
    assert synthesized(blender, moving_a, still_b, 10) == 10  # a walk into a gesture: it keeps its place
    assert synthesized(blender, moving_a, moving_b, 10) == 10  # a walk into a walk: it keeps its arrival
    assert synthesized(blender, still_a, still_b, 10) == 10
    for boundary, requested, frames in ((0, 10, 10), (14, 20, 20), (90, 10, 70)):
        blender = _blender(synth_db, settings.model_copy(update={"blender_boundary_transition_frames": boundary}))
        blender.foot_lock = False
        assert blender.boundary_frames(requested) == frames
        # the new clip keeps TARGET_FRAMES of its 40 frames: a 70-frame boundary takes 2 + 38
        assert synthesized(blender, still_a, moving_b, requested) == min(frames, 2 + 38)


def test_a_held_pose_repeats_its_frame_turned_per_frame_and_names_a_bad_range(synth_db, settings):
    blender = _blender(synth_db, settings)
    rows = [(float(a), 1.0, 2.0) for a in np.linspace(0.0, 90.0, 12)]
    ref = ClipRef(db_version=synth_db.version, clip_id=0, start=3, stop=4, frame_transforms=rows, hold_frames=12)
    clip = blender.materialise(BlendSegment(clip=ref, segment_index=0))
    assert clip.rotations.shape[0] == 12 and ref.nframes == 12
    assert np.allclose(clip.rotations[1:, 1:], clip.rotations[:1, 1:])  # the body's pose is held
    from motioncore.character import rotate_ground

    raw = synth_db.clip_motion(0, 3, 4).root_positions[0, [0, 2]]
    expected = np.stack([rotate_ground(raw, r) + (x, z) for r, x, z in rows])  # each frame placed by its row
    assert np.allclose(clip.root[:, [0, 2]], expected, atol=1e-6)
    with pytest.raises(BlendError) as err:
        blender.materialise(BlendSegment(clip=ref.model_copy(update={"stop": 6}), segment_index=0))
    assert err.value.field == "segments[0].clip.stop"
    with pytest.raises(BlendError) as err:
        blender.materialise(BlendSegment(clip=ref.model_copy(update={"frame_transforms": rows[:5]}), segment_index=0))
    assert err.value.field == "segments[0].clip.frame_transforms"
