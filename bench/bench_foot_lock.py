"""Foot locking: foot skate before and after, and what it costs.

`python -m bench.bench_foot_lock` prints one JSON object:
    {"database_clips_foot_skate": {...}, "stories": {name: {"before": M, "after": M, "frames",
     "generate_s_median"}}, "drift": {"clips", "frames", "amplitude_m", "period_s", "clean": M,
     "before": M, "after": M}, "cost": {...}, "machine"}
with M = {"foot_skate", "contact_foot_speed_mps", "max_joint_step_deg"}:
- foot_skate: GMD's ratio, the share of foot-frames (ankles and toes) where the joint is within
  5 cm of the floor above its rest height and moves over the ground faster than 0.5 m/s
  (speed of frame t from frames t and t+1; the story benchmark's definition);
- contact_foot_speed_mps: mean ground speed of foot joints on the frames the contact rules
  mark in the motion *before* locking (motioncore.contacts.foot_sliding), so both columns
  average the same frames;
- max_joint_step_deg: the largest frame-to-frame rotation of any joint's local rotation
  (a flipped joint would show as a jump above 90 degrees).
Stories: the example stories through the embedded pipeline (what `storymotion generate`
runs), the loaded blender's foot lock off (before) and on (after: its streaming form), with
the wall time of each generation (median of 3) and the largest joint rotation step the lock
added. Drift: database clips whose root is pushed sideways by a smooth sinusoid (synthetic
sliding, like a path follower's correction), before and after the batch pass; "clean" is the
clip as captured. database_clips_foot_skate: the captured clips' own ratio by content (the
metric counts low swinging feet too, so captured walks score about 0.2). Cost: the batch
pass and the streaming pass (30-frame chunks) per minute of motion, medians.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING
from unittest.mock import patch

import numpy as np

from motioncore.contacts import foot_sliding
from motioncore.rotations import quat_angle_between
from motioncore.skeleton import joint_positions
from proto.v1.frames import FrameChunk
from services.blender.domain.foot_lock import (
    MAX_HELD_FRAMES,
    FootLockConfig,
    FootLockStream,
    FootRig,
    _contacts,
    foot_lock,
)

if TYPE_CHECKING:
    from gateway.pipeline.orchestrator import Pipeline
    from motiondb.database import MotionDatabase
    from services.blender.domain.blend import Blender, _Clip

ROOT = Path(__file__).resolve().parents[1]
STORIES = {"park": ("park.txt", "park"), "plaza": ("plaza.txt", "plaza")}  # story file, scene name
SKATE_HEIGHT_M = 0.05
SKATE_SPEED_MPS = 0.5


def foot_skate(feet: np.ndarray, rest_heights: np.ndarray, fps: float) -> float:
    """GMD foot skate ratio of foot joints (T, F, 3) with rest heights (F,) (see module doc)."""
    if len(feet) < 2:
        return 0.0
    speed = np.linalg.norm(np.diff(feet[..., [0, 2]], axis=0), axis=-1) * fps  # (T-1, F)
    low = feet[:-1, :, 1] - rest_heights < SKATE_HEIGHT_M
    return float(np.mean(low & (speed > SKATE_SPEED_MPS)))


def measure(
    rig: FootRig, rot: np.ndarray, root: np.ndarray, contacts: np.ndarray, rest: np.ndarray, fps: float
) -> dict:
    feet = joint_positions(rig.skeleton, rot, root, rig.feet)
    steps = np.degrees(quat_angle_between(rot[1:], rot[:-1])) if len(rot) > 1 else np.zeros(1)
    return {
        "foot_skate": round(foot_skate(feet, rest, fps), 5),
        "contact_foot_speed_mps": round(foot_sliding(feet, contacts, fps), 5),
        "max_joint_step_deg": round(float(steps.max()), 2),
    }


def _pooled(rows: list[tuple[int, dict]]) -> dict:
    """Frame-weighted means of measure() rows (the step: the maximum)."""
    total = sum(n for n, _ in rows)
    out = {k: round(sum(n * m[k] for n, m in rows) / total, 5) for k in ("foot_skate", "contact_foot_speed_mps")}
    for key in ("max_joint_step_deg", "max_added_step_deg"):
        if key in rows[0][1]:
            out[key] = max(m[key] for _, m in rows)
    for key in ("steps_over_90_before", "steps_over_90_after"):
        if key in rows[0][1]:
            out[key] = sum(m[key] for _, m in rows)
    return out


def _blender(pipeline: Pipeline) -> Blender:
    """The embedded pipeline's Blender (the benchmark toggles and wraps it in place)."""
    from gateway.pipeline.inprocess import InProcessBlender

    client = pipeline.stages.blender
    assert isinstance(client, InProcessBlender), "the foot-lock benchmark needs the embedded pipeline"
    return client.blender


def _generate(pipeline: Pipeline, story: str, scene: str, lock: bool) -> tuple[np.ndarray, np.ndarray, float]:
    """(rotations (T, J, 4), root (T, 3), seconds) of one embedded generation, JSON result."""
    from gateway.encoders import ENCODERS
    from proto.v1.gateway import GenerateRequest

    _blender(pipeline).foot_lock = lock  # the pipeline's Blender, toggled in place
    text = (ROOT / "examples" / "stories" / story).read_text()
    started = time.perf_counter()
    with pipeline.start(GenerateRequest(story=text, scene_name=scene, format="json")) as generation:
        body = b"".join(ENCODERS["json"](generation))
    seconds = time.perf_counter() - started
    frames = json.loads(body)["frames"]
    return (
        np.asarray([f["rotations"] for f in frames], dtype=np.float64),
        np.asarray([f["root"] for f in frames], dtype=np.float64),
        seconds,
    )


def bench_stories(db: MotionDatabase, rig: FootRig, rest: np.ndarray, repeats: int = 3) -> dict:
    from gateway.pipeline.factory import build_pipeline
    from gateway.settings import GatewaySettings
    from services.blender.domain.blend import _Junctions

    pipeline = build_pipeline(GatewaySettings(gateway_mode="embedded"), db=db)
    out = {}
    for name, (story, scene) in STORIES.items():
        recorded: list[FrameChunk] = []
        def record(self: _Junctions, clip: _Clip, recorded: list[FrameChunk] = recorded,
                   push: Callable = _Junctions.push) -> list[FrameChunk]:
            chunks = push(self, clip)  # what the lock gets
            recorded.extend(chunks)
            return chunks

        def record_end(self: _Junctions, recorded: list[FrameChunk] = recorded,
                       finish: Callable = _Junctions.finish) -> list[FrameChunk]:
            chunks = finish(self)
            recorded.extend(chunks)
            return chunks

        with patch.object(_Junctions, "push", record), patch.object(_Junctions, "finish", record_end):
            _generate(pipeline, story, scene, True)
        runs = {lock: [_generate(pipeline, story, scene, lock) for _ in range(repeats)] for lock in (False, True)}
        lock_s = _median_s(partial(_lock_stream, rig, recorded), 5)
        (rot0, root0, _), (rot1, root1, _) = runs[False][-1], runs[True][-1]
        feet0 = joint_positions(rig.skeleton, rot0, root0, rig.feet)
        contacts = _contacts(feet0, db.fps, FootLockConfig())
        before, after = (
            measure(rig, rot0, root0, contacts, rest, db.fps),
            measure(rig, rot1, root1, contacts, rest, db.fps),
        )
        offline = foot_lock(rig, rot0, root0, db.fps)
        out[name] = {
            "frames": len(rot0),
            "before": before,
            "after": after | added_steps(rot0, rot1),
            # the pipeline's streaming lock against the batch pass on the same frames (JSON rounds to 1e-6)
            "stream_vs_batch_max_quat_diff": round(float(np.abs(offline - rot1).max()), 7),
            "generate_s_median": {
                "lock_off": round(statistics.median(r[2] for r in runs[False]), 3),
                "lock_on": round(statistics.median(r[2] for r in runs[True]), 3),
            },
            # the streaming lock alone on the chunks the blender gave it in this generation
            "blender_chunks": len(recorded),
            "blender_chunk_frames_median": float(np.median([c.nframes for c in recorded])),
            "stream_lock_s": round(lock_s, 3),
            "stream_lock_ms_per_motion_minute": round(lock_s * 1000 * 60 / (len(rot0) / db.fps), 1),
        }
    return out


def added_steps(before: np.ndarray, after: np.ndarray) -> dict:
    """The largest frame-to-frame joint rotation the lock added, and joints over 90 degrees."""
    if len(before) < 2:
        return {"max_added_step_deg": 0.0, "steps_over_90_before": 0, "steps_over_90_after": 0}
    b = np.degrees(quat_angle_between(before[1:], before[:-1]))
    a = np.degrees(quat_angle_between(after[1:], after[:-1]))
    return {
        "max_added_step_deg": round(float((a - b).max()), 2),
        "steps_over_90_before": int((b > 90).sum()),
        "steps_over_90_after": int((a > 90).sum()),
    }


def bench_reference(db: MotionDatabase, rig: FootRig, rest: np.ndarray) -> dict:
    """foot_skate of the captured clips themselves, by content: the floor the metric allows."""
    feet = np.asarray(db.positions[:, rig.feet], dtype=np.float64)
    groups = {"walk": ("walk", "walk-turn-left", "walk-turn-right"), "run": ("run",), "all": None}
    out = {}
    for name, contents in groups.items():
        rows = [
            (c.nframes, foot_skate(feet[c.start : c.stop], rest, db.fps))
            for c in db.clips
            if contents is None or c.content in contents
        ]
        out[name] = round(sum(n * s for n, s in rows) / sum(n for n, _ in rows), 4)
    return out


def drifted(root: np.ndarray, rot0: np.ndarray, amplitude_m: float, period_s: float, fps: float) -> np.ndarray:
    """root (T, 3) pushed sideways (across the clip's mean heading) by amplitude * sin(2 pi t / period)."""
    travel = root[-1, [0, 2]] - root[0, [0, 2]]
    if np.linalg.norm(travel) < 0.2:  # standing: across the hips' facing instead
        travel = np.array([1.0, 0.0])
    heading = travel / np.linalg.norm(travel)
    side = np.array([-heading[1], 0.0, heading[0]])
    t = np.arange(len(root)) / fps
    return root + side[None] * (amplitude_m * np.sin(2 * np.pi * t / period_s))[:, None]


def bench_drift(db: MotionDatabase, rig: FootRig, rest: np.ndarray, nclips: int = 60,
                amplitude_m: float = 0.15, period_s: float = 2.0) -> dict:
    rng = np.random.default_rng(0)
    ids = rng.choice(db.nclips, size=min(nclips, db.nclips), replace=False)
    rows: dict[str, list] = {"clean": [], "before": [], "after": []}
    frames = 0
    for cid in sorted(int(i) for i in ids):
        m = db.clip_motion(cid)
        rot, root = m.rotations, m.root_positions
        moved = drifted(root, rot, amplitude_m, period_s, db.fps)
        feet = joint_positions(rig.skeleton, rot, moved, rig.feet)
        contacts = _contacts(feet, db.fps, FootLockConfig())
        locked = foot_lock(rig, rot, moved, db.fps)
        n = len(rot)
        frames += n
        rows["clean"].append((n, measure(rig, rot, root, contacts, rest, db.fps)))
        rows["before"].append((n, measure(rig, rot, moved, contacts, rest, db.fps)))
        rows["after"].append((n, measure(rig, locked, moved, contacts, rest, db.fps) | added_steps(rot, locked)))
    return {
        "clips": len(ids),
        "frames": frames,
        "amplitude_m": amplitude_m,
        "period_s": period_s,
        "peak_drift_speed_mps": round(2 * np.pi * amplitude_m / period_s, 3),
        **{k: _pooled(v) for k, v in rows.items()},
    }


def bench_cost(db: MotionDatabase, rig: FootRig, seconds: float = 60.0, repeats: int = 5) -> dict:
    n = int(seconds * db.fps)
    rot = np.asarray(db.rotations[:n], dtype=np.float64)
    root = drifted(np.asarray(db.root_positions[:n], dtype=np.float64), rot, 0.15, 2.0, db.fps)
    chunk = FrameChunk(0, db.fps, root.astype(np.float32), rot.astype(np.float32), np.zeros(n, np.int32))

    def pieces(size: int) -> list[FrameChunk]:
        return [
            replace(
                chunk,
                start_frame=s,
                root_positions=chunk.root_positions[s : s + size],
                rotations=chunk.rotations[s : s + size],
                segment_ids=chunk.segment_ids[s : s + size],
            )
            for s in range(0, n, size)
        ]

    scale = 1000 * 60.0 / seconds
    out: dict = {
        "motion_s": seconds,
        "batch_ms_per_motion_minute": round(_median_s(lambda: foot_lock(rig, rot, root, db.fps), repeats) * scale, 1),
    }
    for size in (5, 30):  # 5: the path follower's continuing picks; 30: clip bodies
        split = pieces(size)
        out[f"stream_ms_per_motion_minute_chunks_of_{size}"] = round(
            _median_s(partial(_lock_stream, rig, split), repeats) * scale, 1
        )
    out["held_back_frames_max"] = MAX_HELD_FRAMES
    return out


def _lock_stream(rig: FootRig, chunks: list[FrameChunk]) -> list[FrameChunk]:
    """The streaming foot lock over the chunks, all of it."""
    return list(FootLockStream(rig).stream(chunks))


def _median_s(fn: Callable[[], object], repeats: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def run_bench(stories: bool = True) -> dict:
    from gateway.metrics import rest_foot_heights
    from motiondb import open_database
    from services.blender.settings import BlenderSettings

    db = open_database(BlenderSettings().db_dir)
    rig = FootRig.from_body_parts(db.skeleton, db.body_parts)
    rest = rest_foot_heights(db.positions, db.contacts, tuple(rig.feet))
    out: dict = {"database_clips_foot_skate": bench_reference(db, rig, rest)}
    if stories:
        out["stories"] = bench_stories(db, rig, rest)
    out["drift"] = bench_drift(db, rig, rest)
    out["cost"] = bench_cost(db, rig)
    out["machine"] = f"{os.cpu_count()}-core {platform.machine()} CPU, python {platform.python_version()}"
    out["load_average_1min"] = round(os.getloadavg()[0], 2)
    return out


if __name__ == "__main__":  # python -m bench.bench_foot_lock [--no-stories]
    print(json.dumps(run_bench(stories="--no-stories" not in sys.argv[1:])))
