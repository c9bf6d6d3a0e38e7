"""Frame-level measures of a story with several characters, from what is delivered.

A cast is generated once through the production cast encoders (gateway.encoders.cast): its
JSON result (CastResult) and one BVH per character. Each character is scored from its BVH
with the story benchmark's independent FK and measures (evaluation.stories.score_story:
arrival, drift, obstacles, trajectory, foot skate, jerk), and the cast as a whole from the
BVHs' hips on the shared clock:
    close frames   frames where two characters' hips are closer than MIN_HIP_SEPARATION_M
                   (a character that has ended stands at its last frame)
    shared clip    frames where two characters play frames of the same database clip, other
                   than held standing poses and segments of one clause (the picks say)
Cost side by side (`cost_side_by_side`): each character generated alone, the cast one
character at a time, and the cast with a thread per character, on the same warm pipeline;
wall seconds and this process's CPU seconds.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from evaluation.bvh_scoring import bvh_world_positions, read_bvh_motion
from evaluation.story_metrics import ground
from proto.v1.cast import MIN_HIP_SEPARATION_M, CastPlan
from proto.v1.gateway import GenerateRequest

if TYPE_CHECKING:
    from gateway.pipeline.orchestrator import Pipeline


def generate_cast_files(pipeline: Pipeline, request: GenerateRequest, cast: CastPlan, out_dir: Path,
                        name: str) -> tuple[dict, dict[str, Path], float]:
    """One generation of `cast`: (the CastResult JSON, character -> its BVH, wall seconds)."""
    from gateway.encoders.cast import cast_bvh_files, cast_result
    from gateway.pipeline.cast import start_cast  # what Pipeline.start does with a CastPlan

    t0 = time.perf_counter()
    generation = start_cast(pipeline, request.model_copy(update={"format": "json"}), cast)
    seconds = time.perf_counter() - t0
    with generation:
        result = cast_result(generation)
        paths = cast_bvh_files(generation, Path(out_dir) / f"{name}.bvh")
    (Path(out_dir) / f"{name}.json").write_text(json.dumps(result))
    return result, {c["name"]: p for c, p in zip(result["characters"], paths, strict=True)}, seconds


def _held(track: np.ndarray, nframes: int) -> np.ndarray:
    return track if len(track) >= nframes else np.concatenate([track, np.repeat(track[-1:], nframes - len(track), 0)])


def _clip_per_frame(character: dict, nframes: int) -> np.ndarray:
    """(nframes,) the database clip each native frame plays (-1: a held pose or nothing), from the picks."""
    out = np.full(nframes, -1, dtype=np.int64)
    for p in character["picks"]:
        if p.get("hold") is not None:
            continue
        start = int(p["output_start_frame"])
        n = int(p["clip"]["stop"]) - int(p["clip"]["start"])
        out[start: start + n] = int(p["clip"]["clip_id"])
    return out


def _clause(segment: dict) -> tuple | None:
    return None if segment.get("source") is None else (segment["source"], tuple(segment.get("story_span") or ()))


def _clause_per_frame(character: dict, nframes: int) -> list:
    segments = character["plan"]["segments"]
    out: list = [None] * nframes
    for p in character["picks"]:
        start = int(p["output_start_frame"])
        n = int(p["clip"].get("hold_frames") or (int(p["clip"]["stop"]) - int(p["clip"]["start"])))
        clause = _clause(segments[int(p["segment_index"])])
        for k in range(start, min(start + n, nframes)):
            out[k] = clause
    return out


def cast_frame_measures(result: dict, hips: dict[str, np.ndarray]) -> dict:
    """The cast's own measures: close frames from the hips (name -> (T, 2) ground track, from the
    BVHs), shared-clip frames from the picks (native frames)."""
    names = [c["name"] for c in result["characters"]]
    n = max(len(hips[name]) for name in names)
    tracks = [_held(hips[name], n) for name in names]
    close = np.zeros(n, dtype=bool)
    closest = float("inf")
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            d = np.linalg.norm(tracks[i] - tracks[j], axis=1)
            close |= d < MIN_HIP_SEPARATION_M
            closest = min(closest, float(d.min()))
    native = max(max((int(p["output_start_frame"]) + int(p["clip"].get("hold_frames") or
                                                             (int(p["clip"]["stop"]) - int(p["clip"]["start"])))
                      for p in c["picks"]), default=0) for c in result["characters"])
    clips = [_clip_per_frame(c, native) for c in result["characters"]]
    clauses = [_clause_per_frame(c, native) for c in result["characters"]]
    shared = np.zeros(native, dtype=bool)
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            same = (clips[i] >= 0) & (clips[i] == clips[j])
            together = np.array([clauses[i][k] is not None and clauses[i][k] == clauses[j][k] for k in range(native)],
                                dtype=bool)
            shared |= same & ~together
    return {
        "frames": n,
        "close_frames": int(close.sum()),
        "min_hip_distance_m": closest,
        "shared_clip_frames": int(shared.sum()),
        "regenerations": int(result.get("regenerations", 0)),
        "waits": sum(1 for c in result["characters"] for s in c["plan"]["segments"]
                     if s["action"] == "stand" and " waits " in (s.get("source") or "")),
    }


def score_cast(result: dict, bvhs: dict[str, Path], scene: dict, db, feet: list[str],  # noqa: ANN001 - MotionDatabase
               rest: np.ndarray) -> dict:
    """Every character scored as a single story from its BVH, and the cast's frame measures."""
    from evaluation.stories import score_story, source_measures

    rows, hips = [], {}
    for character in result["characters"]:
        motion = read_bvh_motion(bvhs[character["name"]])
        positions = bvh_world_positions(motion)
        found = motion.skeleton.find("hip")
        hips[character["name"]] = ground(positions[:, found[0] if found else 0])
        one = character | {"nframes": len(positions)}
        row, _ = score_story(one, motion, scene, rest, source_measures(db, character["picks"], feet, rest))
        row.pop("_arrival")
        row.pop("_drift")
        rows.append({"name": character["name"], "seed": character["seed"]} | row)
    return cast_frame_measures(result, hips) | {"characters": rows}


def cost_side_by_side(pipeline: Pipeline, request: GenerateRequest, cast: CastPlan) -> dict:
    """Seconds (wall and this process's CPU) of each character alone, of the cast one character
    at a time, and of the cast with a thread per character, on the same warm pipeline."""
    from gateway.pipeline.cast import generate_cast, member_seed

    def timed(fn) -> tuple[float, float]:  # noqa: ANN001
        w, c = time.perf_counter(), time.process_time()
        fn()
        return time.perf_counter() - w, time.process_time() - c

    def alone(i: int) -> None:
        member = cast.characters[i]
        one = request.model_copy(update={"seed": member_seed(request.seed, i), "format": "json"})
        with pipeline.start(one, plan=member.plan) as generation:
            for _ in generation.events():
                pass

    alone(0)  # warm: lazily loaded models and caches do not count against the first timing
    singles = [timed(lambda i=i: alone(i)) for i in range(len(cast.characters))]
    sequential = timed(lambda: generate_cast(pipeline, request, cast, workers=1))
    parallel = timed(lambda: generate_cast(pipeline, request, cast))
    one_wall = sum(s[0] for s in singles)
    one_cpu = sum(s[1] for s in singles)
    return {
        "characters": len(cast.characters),
        "alone_wall_s": [round(s[0], 3) for s in singles],
        "alone_sum_wall_s": round(one_wall, 3),
        "alone_sum_cpu_s": round(one_cpu, 3),
        "cast_one_thread_wall_s": round(sequential[0], 3),
        "cast_one_thread_cpu_s": round(sequential[1], 3),
        "cast_threads_wall_s": round(parallel[0], 3),
        "cast_threads_cpu_s": round(parallel[1], 3),
        "cast_over_alone_wall": round(parallel[0] / max(one_wall, 1e-9), 3),
        "cast_over_alone_cpu": round(parallel[1] / max(one_cpu, 1e-9), 3),
    }


__all__ = ["cast_frame_measures", "cost_side_by_side", "generate_cast_files", "score_cast"]
