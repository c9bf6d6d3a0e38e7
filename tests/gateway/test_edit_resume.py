"""An edit resumes at its first changed segment from the previous result's checkpoints: the
stages walk and blend only the tail, and the frames are a full run's bit for bit (resumed,
chained, and after the cache lost the previous result); the checkpoint cache is bounded."""

from __future__ import annotations

import json
import time

import pytest

from gateway.encoders import ENCODERS
from gateway.pipeline.factory import build_pipeline
from gateway.pipeline.resume import Checkpoint, ResultCheckpoints, ResumeCache, thin
from gateway.settings import GatewaySettings
from proto.v1.gateway import GenerateRequest
from services.retrieval.domain.segment_walker import SegmentWalker
from tests.gateway.test_real_pipeline import method

TARGETS = ((4.0, -6.0), (-8.0, -10.0), (10.0, -12.0), (12.0, 2.0))
GESTURES = ("wave-right-hand", "bow", "call", "raise-up-both-hands")


def long_plan() -> dict:
    """Eight segments from coordinates: walks and runs to targets, 2 s gestures between them."""
    segments: list[dict] = []
    for k, (target, gesture) in enumerate(zip(TARGETS, GESTURES, strict=True)):
        segments.append({"kind": "locomotion", "action": "run" if k == 2 else "walk", "target": list(target)})
        segments.append({"kind": "action", "action": gesture, "duration_s": 2.0})
    return {"segments": segments}


@pytest.fixture(scope="module")
def pipeline(real_stages, motion_db):  # its own pipeline: a cache no other test fills
    return build_pipeline(GatewaySettings(gateway_mode="embedded"), real_stages, motion_db)


def run(pipeline, payload: dict) -> dict:
    with pipeline.start(GenerateRequest.model_validate({**payload, "format": "json"})) as generation:
        return json.loads(b"".join(ENCODERS["json"](generation)))


class Walked:
    """Counts the segments retrieval walks (SegmentWalker._segment calls)."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch) -> None:
        self.segments: list[int] = []
        walk = SegmentWalker._segment

        def counted(walker, frames, seg, state, rng):
            self.segments.append(frames.index)
            return walk(walker, frames, seg, state, rng)

        monkeypatch.setattr(SegmentWalker, "_segment", counted)


def edited(plan: dict, index: int) -> dict:
    out = json.loads(json.dumps(plan))
    out["segments"][index]["duration_s"] = 3.5
    return out


def test_an_edit_walks_only_the_tail_and_gives_a_full_runs_frames(pipeline, monkeypatch) -> None:
    payload = {"plan": long_plan(), "scene_name": "park", "seed": 3, "blend_method": method(pipeline)}
    first = run(pipeline, payload)
    assert pipeline.resume_cache.get(first["content_hash"]) is not None  # kept for edits
    plan2 = edited(long_plan(), 5)
    full = run(pipeline, {**payload, "plan": plan2})
    previous = {"plan": first["input_plan"], "seed": 3, "content_hash": first["content_hash"]}
    walked = Walked(monkeypatch)
    edit = run(pipeline, {**payload, "plan": plan2, "previous": previous})
    changed, n = edit["changed_segment"], edit["from_frame"]
    assert changed is not None and changed >= 4 and n > 0
    # the walk went on from the changed segment (or the one before), never from the start
    assert walked.segments and changed - 1 <= walked.segments[0] <= changed
    assert walked.segments == list(range(walked.segments[0], len(full["plan"]["segments"])))
    assert first["frames"][:n] == full["frames"][:n]
    assert edit["frames"] == full["frames"][n:]  # the tail, bit for bit a full run's
    assert edit["nframes"] == full["nframes"] and edit["metrics"] == full["metrics"]
    assert edit["sources"] == full["sources"] and edit["timeline"] == full["timeline"]
    assert edit["synthesized_frames"] == full["synthesized_frames"]

    # an edit of the edit resumes from the edit's own checkpoints
    previous2 = {"plan": edit["input_plan"], "seed": 3, "content_hash": edit["content_hash"]}
    plan3 = edited(plan2, 7)
    full3 = run(pipeline, {**payload, "plan": plan3})
    walked.segments.clear()
    edit3 = run(pipeline, {**payload, "plan": plan3, "previous": previous2})
    assert walked.segments[0] >= edit3["changed_segment"] - 1 > changed
    assert edit3["frames"] == full3["frames"][edit3["from_frame"]:]

    # the previous result no longer in the cache: the prefix is recomputed, the same frames
    pipeline.resume_cache._entries.clear()
    walked.segments.clear()
    again = run(pipeline, {**payload, "plan": plan2, "previous": previous})
    assert walked.segments[0] == 0
    assert again["frames"] == edit["frames"] and again["from_frame"] == n


def test_a_start_pose_or_a_file_format_is_not_recorded(pipeline) -> None:
    from proto.v1.retrieval import StartPose

    payload = {"plan": {"segments": long_plan()["segments"][:2]}, "scene_name": "park", "seed": 0,
               "blend_method": method(pipeline)}
    request = GenerateRequest.model_validate({**payload, "format": "json"})
    with pipeline.start(request, start=StartPose(clip_id=0, frame=0)) as generation:
        done = json.loads(b"".join(ENCODERS["json"](generation)))
    assert pipeline.resume_cache.get(done["content_hash"]) is None  # the hash does not cover a start pose
    with pipeline.start(GenerateRequest.model_validate({**payload, "format": "bvh"})) as generation:
        b"".join(ENCODERS["bvh"](generation))
    assert pipeline.resume_cache.get(done["content_hash"]) is None  # a file's length is fixed first


def entry(key: str, segments: int, nbytes: int) -> ResultCheckpoints:
    cps = {k: Checkpoint(k, None, None, None, None, (), 0, 0, (), nbytes)  # type: ignore[arg-type]
           for k in range(segments)}
    return ResultCheckpoints(key, None, [], cps)  # type: ignore[arg-type]


def test_the_checkpoint_cache_is_bounded_by_results_bytes_and_time(monkeypatch) -> None:
    cache = ResumeCache(max_results=2, max_result_bytes=1000, ttl_s=60.0)
    for key in ("a", "b", "c"):
        cache.put(entry(key, 4, 100))
    assert len(cache) == 2 and cache.get("a") is None and cache.get("b") is not None
    cache.put(entry("d", 40, 100))  # 4000 bytes: thinned to every other checkpoint until it fits
    kept = cache.get("d")
    assert kept is not None and kept.nbytes <= 1000 and sorted(kept.checkpoints) == list(range(0, 40, 4))
    assert cache.get("c") is None  # "b" was used more recently
    now = time.monotonic()
    monkeypatch.setattr(time, "monotonic", lambda: now + 61.0)
    assert cache.get("d") is None  # past its TTL
    big = entry("e", 1, 5000)
    thin(big, 1000)
    assert big.checkpoints == {}
    assert ResumeCache(max_results=0).put(entry("f", 1, 1)) is None
