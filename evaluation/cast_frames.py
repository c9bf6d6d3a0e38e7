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
character at a time, the cast with a thread per character, and the same with every
regeneration made whole (no retake of the tail), on the same warm pipeline; wall seconds and
this process's CPU seconds, and the frames the regenerations made; and the seconds to the first
frame of an NDJSON stream generated whole first (as before) and streamed as frames are final.
"""

from __future__ import annotations

import json
import re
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
    from gateway.pipeline.cast import CastGeneration, start_cast  # what Pipeline.start does with a CastPlan

    t0 = time.perf_counter()
    generation = start_cast(pipeline, request.model_copy(update={"format": "json"}), cast)
    assert isinstance(generation, CastGeneration)  # a file format: generated whole
    seconds = time.perf_counter() - t0
    with generation:
        result = cast_result(generation)
        paths = cast_bvh_files(generation, Path(out_dir) / f"{name}.bvh")
    (Path(out_dir) / f"{name}.json").write_text(json.dumps(result))
    return result, {c["name"]: p for c, p in zip(result["characters"], paths, strict=True)}, seconds


def _held(track: np.ndarray, nframes: int) -> np.ndarray:
    return track if len(track) >= nframes else np.concatenate([track, np.repeat(track[-1:], nframes - len(track), 0)])


def _output_frames(clip: dict) -> int:
    """Output frames a pick's clip reference plays (proto.v1.common.ClipRef.nframes, on its JSON)."""
    if clip.get("rate") is not None:
        return len(clip["frame_transforms"])
    return int(clip.get("hold_frames") or (int(clip["stop"]) - int(clip["start"])))


def _clip_per_frame(character: dict, nframes: int) -> np.ndarray:
    """(nframes,) the database clip each native frame plays (-1: a held pose or nothing), from the picks."""
    out = np.full(nframes, -1, dtype=np.int64)
    for p in character["picks"]:
        if p.get("hold") is not None:
            continue
        start = int(p["output_start_frame"])
        n = _output_frames(p["clip"])
        out[start: start + n] = int(p["clip"]["clip_id"])
    return out


def _clause(segment: dict) -> tuple | None:
    return None if segment.get("source") is None else (segment["source"], tuple(segment.get("story_span") or ()))


def _clause_per_frame(character: dict, nframes: int) -> list:
    segments = character["plan"]["segments"]
    out: list = [None] * nframes
    for p in character["picks"]:
        start = int(p["output_start_frame"])
        n = _output_frames(p["clip"])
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
    native = max(max((int(p["output_start_frame"]) + _output_frames(p["clip"]) for p in c["picks"]), default=0)
                 for c in result["characters"])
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
        # the generator's waits (gateway.pipeline.cast names them so), not the story's or the planner's
        "waits": sum(1 for c in result["characters"] for s in c["plan"]["segments"]
                     if s["action"] == "stand" and re.search(r" waits [\d.]+ s before segment \d+ .* to let ",
                                                             s.get("source") or "")),
        # the waits that kept a tie on the clock (gateway.pipeline.cast_ties)
        "tie_waits": sum(1 for c in result["characters"] for s in c["plan"]["segments"]
                         if s["action"] == "stand" and re.search(r" stands [\d.]+ s before segment \d+ .* until ",
                                                                 s.get("source") or "")),
    }


def planned_end_errors(character: dict, hip_xz: np.ndarray) -> list[float]:
    """Ground distance from the hip to each place-bound walk's own planned end point (path[-1]) at
    the walk's last generated frame, metres. Two characters that meet at one place stand beside
    it, apart (the cast planner's spots), so their arrival at the named place's centre is
    measured (score_story) and so is this: whether each got where its own plan sent it."""
    segments = character["plan"]["segments"]
    out = []
    for t in character.get("timeline") or []:
        seg = segments[int(t["index"])]
        if seg["kind"] != "locomotion" or not seg.get("location") or len(seg["path"]) < 2:
            continue
        frame = min(max(int(t["stop_frame"]) - 1, 0), len(hip_xz) - 1)
        out.append(float(np.linalg.norm(hip_xz[frame] - np.asarray(seg["path"][-1], dtype=float))))
    return out


def score_cast(result: dict, bvhs: dict[str, Path], scene: dict, db, feet: list[str],  # noqa: ANN001 - MotionDatabase
               rest: np.ndarray) -> dict:
    """Every character scored as a single story from its BVH, and the cast's frame measures."""
    return score_cast_hips(result, bvhs, scene, db, feet, rest)[0]


def score_cast_hips(result: dict, bvhs: dict[str, Path], scene: dict, db, feet: list[str],  # noqa: ANN001
                    rest: np.ndarray) -> tuple[dict, dict[str, np.ndarray]]:
    """score_cast, and each character's hips (T, 2) from its BVH, held at its last frame to the longest."""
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
        ends = planned_end_errors(character, hips[character["name"]])
        rows.append({"name": character["name"], "seed": character["seed"]} | row | {
            "arrival_to_planned_end_max_m": max(ends) if ends else float("nan"), "planned_ends": len(ends)})
    n = max(len(h) for h in hips.values())
    return cast_frame_measures(result, hips) | {"characters": rows}, {k: _held(h, n) for k, h in hips.items()}


def cost_side_by_side(pipeline: Pipeline, request: GenerateRequest, cast: CastPlan) -> dict:
    """Seconds (wall and this process's CPU) of each character alone, of the cast one character
    at a time, of the cast with a thread per character, and of that with whole regenerations,
    on the same warm pipeline."""
    from gateway.pipeline.cast import generate_cast, member_seed

    outcomes = []

    def timed(fn) -> tuple[float, float]:  # noqa: ANN001
        w, c = time.perf_counter(), time.process_time()
        outcomes.append(fn())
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
    whole = timed(lambda: generate_cast(pipeline, request, cast, retakes=False))
    retaken, remade = outcomes[-2], outcomes[-1]
    streamed = first_frame_side_by_side(pipeline, request, cast)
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
        "cast_whole_regenerations_wall_s": round(whole[0], 3),
        "cast_whole_regenerations_cpu_s": round(whole[1], 3),
        "whole_over_alone_wall": round(whole[0] / max(one_wall, 1e-9), 3),
        "whole_over_alone_cpu": round(whole[1] / max(one_cpu, 1e-9), 3),
        "regenerations": retaken.regenerations,
        "regenerated_frames": retaken.regenerated_frames,
        "whole_regenerations": remade.regenerations,
        "whole_regenerated_frames": remade.regenerated_frames,
        "frames": sum(r.nframes for r in retaken.runs),
    } | streamed


def first_frame_side_by_side(pipeline: Pipeline, request: GenerateRequest, cast: CastPlan) -> dict:
    """Seconds to the first frames message of an NDJSON stream of the cast, and to its end: every
    character generated and checked first (as streams were), and streamed as the frames are final."""
    from gateway.encoders.cast import cast_message_texts
    from gateway.pipeline.cast import CastGeneration, generate_cast, start_cast

    stream = request.model_copy(update={"format": "ndjson"})

    errors: list[str] = []

    def run(start) -> tuple[float, float]:  # noqa: ANN001 - () -> CastGeneration | LiveCast
        t0 = time.perf_counter()
        first = None
        with start() as generation:
            for kind, text in cast_message_texts(generation):
                if kind == "frames" and first is None:
                    first = time.perf_counter() - t0
                elif kind == "error":  # the stream's own report: kept, not a silent NaN
                    errors.append(json.loads(text)["error"]["message"])
        return (first if first is not None else float("nan")), time.perf_counter() - t0

    whole = run(lambda: CastGeneration(pipeline, stream, generate_cast(pipeline, stream, cast)))
    live = run(lambda: start_cast(pipeline, stream, cast))
    return {
        "first_frame_whole_s": round(whole[0], 3), "stream_whole_s": round(whole[1], 3),
        "first_frame_streamed_s": round(live[0], 3), "stream_streamed_s": round(live[1], 3),
        "stream_errors": errors,
    }


def _median(values: list[float]) -> float | None:
    return round(float(np.median(values)), 3) if values else None


class FrameLevel:
    """`storymotion eval characters --frames`: each story of the benchmark generated as the
    gateway generates it (check_request plans it with the database's speeds; a CastPlan goes
    through gateway.pipeline.cast), its BVHs scored (score_cast); `frames_for` is
    evaluation.characters.run_characters' hook (the hips it scores separation on), `summary()`
    the frame-level figures over the split, with the cost side by side on the first
    `cost_stories` stories and every story with a retake (0: none at all)."""

    def __init__(self, stages=None, seed: int = 0, cost_stories: int = 3) -> None:  # noqa: ANN001 - EvalStages
        from evaluation.stages import default_blend_method, load_stages
        from evaluation.stories import FOOT_NAMES, foot_rest_heights

        self.stages = stages if stages is not None else load_stages()
        self.pipeline, self.db = self.stages.pipeline, self.stages.db
        self.method = default_blend_method(self.stages)
        self.feet = [n for n in self.db.skeleton.joint_names if any(f in n.lower() for f in FOOT_NAMES)]
        self.rest = foot_rest_heights(self.db, self.feet)
        self.seed = seed
        self.cost_stories = cost_stories
        self.rows: list[dict] = []
        self.costs: list[dict] = []

    def frames_for(self, story, _planned) -> dict[str, np.ndarray]:  # noqa: ANN001 - CastStory, its plan-level plan
        import tempfile

        from evaluation.stories import load_scene
        from gateway.validation import check_request
        from proto.v1.plan import Scene

        scene = load_scene(story.scene)
        request = GenerateRequest(story=story.text, scene=Scene.model_validate(scene), seed=self.seed,
                                  blend_method=self.method, format="json")
        checked = check_request(self.pipeline, request)
        if not isinstance(checked.plan, CastPlan):
            self.rows.append({"id": story.id, "error": "planned as one character"})
            return {}
        with tempfile.TemporaryDirectory(prefix="storymotion-cast-") as tmp:
            result, bvhs, seconds = generate_cast_files(self.pipeline, request, checked.plan, Path(tmp), story.id)
            scores, hips = score_cast_hips(result, bvhs, scene, self.db, self.feet, self.rest)
        self.rows.append({"id": story.id, "seconds": round(seconds, 2)} | scores)
        if self.cost_stories and (len(self.costs) < self.cost_stories or result.get("regenerations")):  # and retakes
            self.costs.append({"id": story.id} | cost_side_by_side(self.pipeline, request, checked.plan))
        return hips

    def summary(self) -> dict:
        ok = [r for r in self.rows if "error" not in r]
        chars = [c for r in ok for c in r["characters"]]

        def values(key: str) -> np.ndarray:
            return np.asarray([c[key] for c in chars if c[key] is not None and np.isfinite(c[key])], dtype=float)

        def p95(key: str) -> float | None:
            v = values(key)
            return round(float(np.percentile(v, 95)), 4) if v.size else None

        def most(key: str) -> float | None:
            v = values(key)
            return round(float(v.max()), 4) if v.size else None

        from evaluation.stories import _rounded  # NaN (no arrival to score) as null, 4 decimals

        wall = [c["cast_over_alone_wall"] for c in self.costs]
        cpu = [c["cast_over_alone_cpu"] for c in self.costs]
        retaken = [c for c in self.costs if c["regenerations"]]
        return _rounded({
            "stories": len(self.rows), "generated": len(ok), "errors": [r for r in self.rows if "error" in r],
            "characters": len(chars), "blend_method": self.method, "seed": self.seed, "db_version": self.db.version,
            "close_frames": sum(r["close_frames"] for r in ok),
            "min_hip_distance_m": round(min((r["min_hip_distance_m"] for r in ok), default=float("nan")), 4),
            "shared_clip_frames": sum(r["shared_clip_frames"] for r in ok),
            "regenerations": sum(r["regenerations"] for r in ok), "waits": sum(r["waits"] for r in ok),
            "tie_waits": sum(r["tie_waits"] for r in ok),
            "arrival_p95_m": p95("arrival_p95_m"), "arrival_max_m": most("arrival_max_m"),
            "arrival_to_planned_end_max_m": most("arrival_to_planned_end_max_m"),
            "drift_p95_m": p95("drift_p95_m"), "drift_max_m": most("drift_max_m"),
            "obstacle_frames": int(sum(c["obstacle_frames"] for c in chars)),
            "foot_skate_max": most("foot_skate"), "jerk_p99_max": most("jerk_p99"),
            "trajectory_error_max_m": most("trajectory_error_m"),
            "cost": self.costs,
            "cost_cast_over_alone_wall_max": round(max(wall), 3) if wall else None,
            "cost_cast_over_alone_cpu_max": round(max(cpu), 3) if cpu else None,
            "first_frame_whole_s_median": _median([c["first_frame_whole_s"] for c in self.costs]),
            "first_frame_streamed_s_median": _median([c["first_frame_streamed_s"] for c in self.costs]),
            "cost_with_regenerations_over_alone_wall_max": max((c["cast_over_alone_wall"] for c in retaken),
                                                                default=None),
            "cost_with_regenerations_over_alone_cpu_max": max((c["cast_over_alone_cpu"] for c in retaken),
                                                               default=None),
            "per_story": self.rows,
        })


__all__ = ["FrameLevel", "cast_frame_measures", "cost_side_by_side", "first_frame_side_by_side", "generate_cast_files",
           "score_cast", "score_cast_hips"]
