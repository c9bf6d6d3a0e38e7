"""A cast streamed as its frames are final (gateway.pipeline.cast_stream, gateway.encoders.cast)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gateway.encoders.cast import cast_message_texts
from gateway.pipeline.cast import start_cast
from gateway.pipeline.cast_stream import FirstPass, LiveCast, final_horizon, restart_frame
from proto.v1.frames import FrameChunk
from proto.v1.gateway import CastMessage
from proto.v1.plan import Plan, Segment
from proto.v1.retrieval import ClipRef, Pick
from tests.gateway.test_cast_generation import late_crossing, request_  # noqa: F401 - fixtures


def _segment(i: int, kind: str, start: float, end: float) -> Segment:
    return Segment(index=i, text=kind, kind=kind, action="walk" if kind == "locomotion" else "stand",
                   start_s=start, end_s=end, path=[[0.0, 0.0]], facing=[0.0], duration_source="story")


def _plan(*kinds: str) -> Plan:
    segs = [_segment(i, k, 2.0 * i, 2.0 * i + 2.0) for i, k in enumerate(kinds)]
    return Plan.model_construct(segments=segs, duration_s=2.0 * len(kinds))


def _part(x0: float, dx: float, segment_lengths: list[int], finished: bool = False) -> FirstPass:
    """A character moving dx a frame along x from x0; segment k lasts segment_lengths[k] frames."""
    ids = np.concatenate([np.full(n, k, np.int32) for k, n in enumerate(segment_lengths)])
    n = len(ids)
    root = np.zeros((n, 3), np.float32)
    root[:, 0] = x0 + dx * np.arange(n)
    chunk = FrameChunk(start_frame=0, fps=30.0, root_positions=root, rotations=np.zeros((n, 1, 4), np.float32),
                       segment_ids=ids)
    picks, at = [], 0
    for k, length in enumerate(segment_lengths):
        clip = ClipRef(db_version="v", clip_id=100 * k + int(x0), start=0, stop=length, rotation_deg=0.0,
                       translation_m=(0.0, 0.0))
        picks.append(Pick(segment_index=k, clip=clip, output_start_frame=at, caption="c", similarity=1.0,
                          feature_cost=0.0))
        at += length
    return FirstPass(picks, [chunk], n, finished)


def test_the_horizon_stops_at_the_start_of_the_walk_a_fault_could_redo() -> None:
    plan = _plan("locomotion", "locomotion", "action")
    # far apart, both still going: every frame both made is final, less what a fault just after
    # the slower one would redo (its segment there, from its start - transition - look-ahead)
    a, b = _part(0.0, 0.0, [30, 60, 30]), _part(10.0, 0.0, [30, 40])
    assert restart_frame(b, plan, 70, 10, 30.0) == 30 - 12
    assert final_horizon([a, b], [plan, plan], 10, 30.0) == 18
    # in the first segment a fault redoes the whole character: nothing is final
    assert restart_frame(b, plan, 20, 10, 30.0) == 0
    assert final_horizon([a, _part(10.0, 0.0, [20])], [plan, plan], 10, 30.0) == 0
    # an action after a walk: a wait goes before the walk, so the walk's start bounds the horizon
    assert restart_frame(a, plan, 110, 10, 30.0) == 30 - 12
    assert restart_frame(a, _plan("locomotion", "locomotion", "locomotion"), 110, 10, 30.0) == 90 - 12
    # both finished, hips close from frame 46 (b walks into a): the restart before it
    a2, b2 = _part(0.0, 0.0, [30, 60, 30], True), _part(5.0, -0.1, [30, 60], True)
    assert final_horizon([a2, b2], [plan, plan], 10, 30.0) == 18
    # both finished and nothing to fix: every frame is final
    assert final_horizon([a2, _part(10.0, 0.0, [30, 60], True)], [plan, plan], 10, 30.0) == 120


@pytest.fixture(scope="module")
def streamed(real_pipeline, late_crossing, request_):  # noqa: F811
    live = start_cast(real_pipeline, request_.model_copy(update={"format": "ndjson"}), late_crossing)
    assert isinstance(live, LiveCast)
    early: list[int] = []  # frames sent before the generation ended
    texts = []
    with live:
        for kind, text in cast_message_texts(live):
            texts.append((kind, text))
            if kind == "frames" and not live._ended.is_set():
                early.append(len(json.loads(text)["frames"]))
    return live, texts, early


def test_frames_go_out_before_the_checks_end_and_are_the_results(streamed) -> None:
    live, texts, early = streamed
    kinds = [k for k, _ in texts]
    assert kinds[0] == "cast" and not CastMessage.model_validate_json(texts[0][1]).final
    assert kinds[1:3] == ["plan", "plan"] and kinds[-2:] == ["done", "done"]
    final = [CastMessage.model_validate_json(t) for k, t in texts[1:] if k == "cast"]
    assert len(final) == 1 and final[0].final and final[0].spacing.close_frames == 0
    assert final[0].regenerations == live.outcome.regenerations >= 1
    assert not any("sent early" in w for w in final[0].warnings)
    assert sum(early) > 0  # some frames went out while the cast was still being generated and checked
    frames: dict[str, list] = {r.name: [] for r in live.runs}
    picks: dict[str, list] = {r.name: [] for r in live.runs}
    for kind, text in texts:
        m = json.loads(text)
        if kind == "frames":
            frames[m["character"]] += m["frames"]
        elif kind == "pick":
            picks[m["character"]].append(m["pick"]["output_start_frame"])
    for run in live.runs:  # every frame once, in order, the generated cast's
        got = frames[run.name]
        assert [f["frame"] for f in got] == list(range(run.nframes))
        root = np.concatenate([c.root_positions for c in run.chunks])
        assert np.allclose([f["root"] for f in got], root, atol=1e-4)
        assert picks[run.name] == [p.output_start_frame for p in run.picks]


def test_the_streamed_messages_validate_against_the_asyncapi(streamed) -> None:
    from gateway.asyncapi import asyncapi_document
    from tests.clients.test_stream_contract import payload_validator

    _, texts, _ = streamed
    doc = asyncapi_document("StoryMotion", "test")
    names = {"cast": "CastMessage", "plan": "PlanMessage", "pick": "PickMessage", "frames": "FramesMessage",
             "done": "DoneMessage"}
    validators = {k: payload_validator(doc, name) for k, name in names.items()}
    for kind, text in texts:
        errors = [e.message for e in validators[kind].iter_errors(json.loads(text))]
        assert errors == [], (kind, errors[:3])
