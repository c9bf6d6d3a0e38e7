"""The language benchmark at frame level (`storymotion eval language --frames`): each prompt whose
expectations say a displacement, a speed, a final turn, no travel or repetitions is generated
through the production pipeline (what `storymotion generate` runs: the embedded gateway
pipeline, the prompt's scene or the open floor, seed 0, the default blend method) and its
output frames are measured against what was asked.

What a frame check reads (output frames at the result's fps; hip = the root joint's ground
point, facing = from the thighs, motioncore.character.facing_directions):

  displacement  the hip's last ground point minus its first, in the start's frame (the plan's
                start facing; evaluation.language_checks.heading). Where the prompt states a
                distance in units (its tolerance at most STATED_DISTANCE_TOL_M), the ground
                distance from there to the stated (forward, left) <= FRAME_DISPLACEMENT_TOL_M
                (an axis it does not state: no error on it); otherwise (steps, "about", a
                bound only) the distance to the plan's own end (evaluation.language_checks
                .net_displacement) <= FRAME_DISPLACEMENT_TOL_M and the stated values within
                the prompt's tolerance; the bounds (forward_min ...) as stated
  speed         the hip's ground path over the travelling locomotion segments' frames
                (sampled every SPEED_SAMPLE_FRAMES, so the hip's sway within a step does not
                count as travel) / their seconds; the prompt's mps +- its relative tolerance
                (default 15 %), min, max
  turn          the facing of the last frame minus the first's (FACING_WINDOW), wrapped to
                (-180, 180]: within the prompt's tolerance (default FRAME_TURN_TOL_DEG) of
                its turn, and within FRAME_TURN_TOL_DEG of the plan's (language_checks
                .facing_change; a story's "turns around" after a walk that turned is wider)
  no_travel     the hip's largest ground distance from its first frame < NO_TRAVEL_M; and every
                standing segment of the plan (language_checks.is_standing): its hip moves less
                than that from the segment's first frame
  repetitions   the segments whose action matches that were played (frames, and a clip that is
                not a held pose), each counting its repetitions; the prompt's count / min
  obstacles     hip frames inside a scene obstacle (evaluation.story_metrics.obstacle_mask): 0

A prompt the scheduler refuses where the prompt allows or wants a refusal is not generated;
one it refuses that wants a plan fails ("not generated").
"""

from __future__ import annotations

import logging
import statistics
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from evaluation.language_checks import (
    DEFAULT_SPEED_REL_TOL,
    NO_TRAVEL_M,
    action_ok,
    facing_change,
    heading,
    is_standing,
    net_displacement,
    path_length,
    repetitions_of,
)
from evaluation.story_metrics import obstacle_mask
from motioncore.character import wrap_angle_deg
from proto.v1.plan import Plan

if TYPE_CHECKING:
    from evaluation.language import Prompt
    from gateway.pipeline.orchestrator import Pipeline

log = logging.getLogger("storymotion.eval.language")

FRAME_KEYS = ("displacement", "speed", "turn", "no_travel", "repetitions")
FRAME_DISPLACEMENT_TOL_M = 0.15
STATED_DISTANCE_TOL_M = 0.3  # the prompts' tolerance for a distance said in m, cm or ft
FRAME_TURN_TOL_DEG = 20.0
FACING_WINDOW = 1  # frames averaged at each end: a turn on the spot is eased into its last frame, so a
# longer window reads it short (10 frames: 73 of 90 degrees); a walk's thighs swing a few degrees
SPEED_SAMPLE_FRAMES = 15  # half a second at 30 fps: about one step


class FramesError(ValueError):
    """A generation result the frame checks cannot read."""


def wants_frames(prompt: Prompt) -> bool:
    """Whether the prompt's expectations say something the frames can show."""
    return prompt.expect.get("error") is not True and any(k in prompt.expect for k in FRAME_KEYS)


@dataclass(frozen=True)
class Motion:
    """What a user sees of one generation: hip (T, 2) ground points, facing (T,) degrees, the
    segments' output frames [start, stop), the frame rate, and the plan."""

    hip: np.ndarray
    facing: np.ndarray
    spans: dict[int, tuple[int, int]]
    fps: float
    plan: Plan
    picks: list[dict]


def motion_from_result(result: dict, skeleton: Any, thighs: tuple[int, int]) -> Motion:  # noqa: ANN401 - Skeleton
    """The Motion of a gateway JSON result (frames with local rotations and root), by the
    production forward kinematics. `thighs`: the left and right thigh joint indices."""
    from motioncore.character import direction_to_angle_deg, facing_directions
    from motioncore.skeleton import forward_kinematics

    frames = result.get("frames") or []
    if not frames:
        raise FramesError("the result has no frames")
    rotations = np.asarray([f["rotations"] for f in frames], dtype=np.float64)  # (T, J, 4)
    root = np.asarray([f["root"] for f in frames], dtype=np.float64)  # (T, 3)
    positions, _ = forward_kinematics(skeleton, rotations, root)  # (T, J, 3)
    facing = direction_to_angle_deg(facing_directions(positions[:, thighs[0]], positions[:, thighs[1]]))
    spans = {int(t["index"]): (int(t["start_frame"]), int(t["stop_frame"])) for t in result.get("timeline") or []}
    return Motion(root[:, [0, 2]], facing, spans, float(result["fps"]), Plan.model_validate(result["plan"]),
                  list(result.get("picks") or []))


# ------------------------------------------------------------------------------------------
# Measures: pure functions of the frames
# ------------------------------------------------------------------------------------------


def displacement_in_start_frame(hip: np.ndarray, start_facing_deg: float) -> tuple[float, float]:
    """(forward, left) metres from the hip's first ground point (T, 2) to its last, in the frame
    of a character facing `start_facing_deg`."""
    d = np.asarray(hip[-1], dtype=np.float64) - np.asarray(hip[0], dtype=np.float64)
    return float(d @ heading(start_facing_deg)), float(d @ heading(start_facing_deg + 90.0))


def _mean_angle_deg(angles: np.ndarray) -> float:
    r = np.radians(np.asarray(angles, dtype=np.float64))
    return float(np.degrees(np.arctan2(np.sin(r).mean(), np.cos(r).mean())))


def final_turn_deg(facing: np.ndarray, window: int = FACING_WINDOW) -> float:
    """The mean facing of the last `window` frames minus that of the first, degrees wrapped to
    (-180, 180]; + = turned left. facing: (T,) degrees."""
    n = max(1, min(window, len(facing)))
    return wrap_angle_deg(_mean_angle_deg(facing[-n:]) - _mean_angle_deg(facing[:n]))


def largest_excursion(hip: np.ndarray) -> float:
    """The largest ground distance of the hip (T, 2) from its first point, metres."""
    hip = np.asarray(hip, dtype=np.float64)
    return float(np.linalg.norm(hip - hip[0], axis=1).max()) if len(hip) else 0.0


def sampled_path_length(hip: np.ndarray, every: int = SPEED_SAMPLE_FRAMES) -> float:
    """Ground length of the hip track (T, 2) sampled every `every` frames and at its last, metres."""
    if len(hip) < 2:
        return 0.0
    keep = list(range(0, len(hip), every))
    if keep[-1] != len(hip) - 1:
        keep.append(len(hip) - 1)
    return path_length(np.asarray(hip, dtype=np.float64)[keep].tolist())


def travel_speed_frames(motion: Motion) -> float | None:
    """The hip's speed over the frames of the plan's travelling locomotion segments, m/s; None
    when no such segment was played."""
    metres = frames = 0.0
    for k, s in enumerate(motion.plan.segments):
        if s.kind != "locomotion" or path_length(s.path) < NO_TRAVEL_M or k not in motion.spans:
            continue
        start, stop = motion.spans[k]
        stop = min(stop, len(motion.hip) - 1)  # the segment ends where the next frame begins
        if stop <= start:
            continue
        metres += sampled_path_length(motion.hip[start:stop + 1])
        frames += stop - start
    return metres / (frames / motion.fps) if frames > 0 else None


def played_repetitions(motion: Motion, action: str | list[str]) -> int:
    """Repetitions of the segments whose action matches that were played: output frames and a
    clip that is not a held pose."""
    played = {int(p["segment_index"]) for p in motion.picks if p.get("hold") is None}
    return sum(repetitions_of(s) for k, s in enumerate(motion.plan.segments)
               if action_ok(action, s.action) and k in played and k in motion.spans
               and motion.spans[k][1] > motion.spans[k][0])


# ------------------------------------------------------------------------------------------
# The check
# ------------------------------------------------------------------------------------------


def _angle_off(a: float, b: float) -> float:
    """|a - b| in degrees, the short way round."""
    return abs(wrap_angle_deg(a - b))


def _near(name: str, value: float, want: float, tol: float, unit: str = "m") -> list[str]:
    return [] if abs(value - want) <= tol else [f"{name} {value:.2f} {unit}, want {want:g} +- {tol:g}"]


def _check_displacement(spec: dict[str, Any], motion: Motion, measured: dict[str, Any]) -> list[str]:
    fwd, left = displacement_in_start_frame(motion.hip, motion.plan.start_facing)
    measured |= {"forward_m": round(fwd, 3), "left_m": round(left, 3)}
    tol = float(spec.get("tol", 0.3))
    stated = tol <= STATED_DISTANCE_TOL_M
    why: list[str] = []
    if stated:
        # the point asked for (a missing axis: where the frames are), the ground distance to it
        want = np.array([float(spec.get("forward", fwd)), float(spec.get("left", left))])
        what = "the stated end"
    else:
        want = np.array(net_displacement(motion.plan))
        what = "the plan's end"
        measured |= {"plan_forward_m": round(float(want[0]), 3), "plan_left_m": round(float(want[1]), 3)}
        for key, value in (("forward", fwd), ("left", left)):
            if key in spec and abs(value - float(spec[key])) > tol:
                why.append(f"{key} {value:.2f} m, want {spec[key]:g} +- {tol:g}")
    off = float(np.linalg.norm(np.array([fwd, left]) - want))
    measured["end_error_m"] = round(off, 3)
    if off > FRAME_DISPLACEMENT_TOL_M:
        why.append(f"ends {off:.2f} m from {what} ({want[0]:.2f} forward, {want[1]:.2f} left), "
                   f"want <= {FRAME_DISPLACEMENT_TOL_M:g}")
    for key, value in (("forward", fwd), ("left", left)):
        if f"{key}_min" in spec and value < spec[f"{key}_min"]:
            why.append(f"{key} {value:.2f} m, want >= {spec[f'{key}_min']}")
        if f"{key}_max" in spec and value > spec[f"{key}_max"]:
            why.append(f"{key} {value:.2f} m, want <= {spec[f'{key}_max']}")
    return why


def _check_speed(spec: dict[str, Any], motion: Motion, measured: dict[str, Any]) -> list[str]:
    speed = travel_speed_frames(motion)
    if speed is None:
        return ["speed: no travelling locomotion segment was played"]
    measured["speed_mps"] = round(speed, 3)
    why = []
    if "mps" in spec:
        rel = float(spec.get("rel", DEFAULT_SPEED_REL_TOL))
        why += _near("speed", speed, float(spec["mps"]), rel * float(spec["mps"]), "m/s")
    if "min" in spec and speed < spec["min"]:
        why.append(f"speed {speed:.2f} m/s, want >= {spec['min']}")
    if "max" in spec and speed > spec["max"]:
        why.append(f"speed {speed:.2f} m/s, want <= {spec['max']}")
    return why


def _check_standing(expect: dict[str, Any], motion: Motion, measured: dict[str, Any]) -> list[str]:
    why = []
    if expect.get("no_travel"):
        moved = largest_excursion(motion.hip)
        measured["hip_excursion_m"] = round(moved, 3)
        if moved >= NO_TRAVEL_M:
            why.append(f"hip moves {moved:.2f} m, want < {NO_TRAVEL_M} m (no travel)")
    for k, s in enumerate(motion.plan.segments):
        if is_standing(s) and k in motion.spans:
            start, stop = motion.spans[k]
            moved = largest_excursion(motion.hip[start:stop])
            measured.setdefault("standing_excursion_m", []).append(round(moved, 3))
            if moved >= NO_TRAVEL_M:
                why.append(f"standing segment {k} ({s.action}): hip moves {moved:.2f} m, want < {NO_TRAVEL_M} m")
    return why


def check_frames(expect: dict[str, Any], motion: Motion, obstacles: list[dict]) -> tuple[list[str], dict[str, Any]]:
    """(why the frames fail the expectations (empty: right), the measured numbers)."""
    measured: dict[str, Any] = {"frames": len(motion.hip)}
    why: list[str] = []
    if "displacement" in expect:
        why += _check_displacement(expect["displacement"], motion, measured)
    if "speed" in expect:
        why += _check_speed(expect["speed"], motion, measured)
    if "turn" in expect:
        turned = final_turn_deg(motion.facing)
        planned = facing_change(motion.plan)
        measured |= {"turn_deg": round(turned, 1), "plan_turn_deg": round(planned, 1)}
        tol = float(expect["turn"].get("tol", FRAME_TURN_TOL_DEG))
        if _angle_off(turned, float(expect["turn"]["deg"])) > tol:
            why.append(f"turn {turned:.0f} deg, want {expect['turn']['deg']} +- {tol:g}")
        if _angle_off(turned, planned) > FRAME_TURN_TOL_DEG:
            why.append(f"turn {turned:.0f} deg, the plan's {planned:.0f} +- {FRAME_TURN_TOL_DEG:g}")
    why += _check_standing(expect, motion, measured)
    if "repetitions" in expect:
        spec = expect["repetitions"]
        n = played_repetitions(motion, spec["action"])
        measured["repetitions"] = n
        if "count" in spec and n != spec["count"]:
            why.append(f"repetitions played of {spec['action']}: {n}, want {spec['count']}")
        if "min" in spec and n < spec["min"]:
            why.append(f"repetitions played of {spec['action']}: {n}, want >= {spec['min']}")
    inside = int(obstacle_mask(motion.hip, obstacles).sum()) if obstacles else 0
    measured["obstacle_frames"] = inside
    if inside:
        why.append(f"{inside} hip frames inside an obstacle, want 0")
    return why, measured


# ------------------------------------------------------------------------------------------
# Generation through the production pipeline
# ------------------------------------------------------------------------------------------


class FrameLevel:
    """One embedded gateway pipeline (as `storymotion generate` builds it), the database's
    skeleton and thighs, scenes read once; `generate` a prompt, `score` a split."""

    def __init__(self, pipeline: Pipeline | None = None) -> None:
        from gateway.pipeline.factory import build_pipeline
        from gateway.settings import GatewaySettings
        from gateway.validation import default_blend_method
        from motioncore.body import find_body
        from motiondb.database import open_database
        from motiondb.settings import DatabaseSettings

        self.pipeline = pipeline or build_pipeline(GatewaySettings(gateway_mode="embedded"))
        self.blend_method = default_blend_method(self.pipeline)
        db = open_database(DatabaseSettings().db_dir)
        self.skeleton = db.skeleton
        legs = find_body(db.skeleton).legs
        self.thighs = (legs[0].upper, legs[1].upper)
        self._obstacles: dict[str | None, list[dict]] = {None: []}

    def obstacles(self, scene: str | None) -> list[dict]:
        if scene is not None and scene not in self._obstacles:
            from evaluation.stories import load_scene

            self._obstacles[scene] = list(load_scene(scene).get("obstacles", []))
        return self._obstacles[scene]

    def generate(self, prompt: Prompt, out_dir: Path, backend: str = "rules") -> dict:
        """The gateway JSON result of the prompt (seed 0, planned by `backend`), its BVH written
        to out_dir/<id>.bvh."""
        from evaluation.stories import generate
        from proto.v1.gateway import GenerateRequest

        request = GenerateRequest(story=prompt.text, scene_name=prompt.scene, seed=0, blend_method=self.blend_method,
                                  backend=backend)
        result, _ = generate(self.pipeline, request, out_dir, prompt.id)
        return result

    def score(self, prompts: list[Prompt], out_dir: Path | None = None, backend: str = "rules") -> dict[str, Any]:
        """{"prompts", "right", "right_share", "by_category", "failures" (with the measured
        numbers), "refused_as_allowed", "measured" (every prompt's numbers), "blend_method",
        "backend", "plan_backends" (those that made the generated plans), "generate_s_median"}
        over the prompts that wants_frames."""
        from gateway.errors import GatewayError

        chosen = [p for p in prompts if wants_frames(p)]
        by: dict[str, dict[str, Any]] = {}
        failures: list[dict[str, Any]] = []
        refused_ok: list[str] = []
        seconds: list[float] = []
        measures: dict[str, dict[str, Any]] = {}
        planned_by: set[str] = set()  # the backends whose plans were generated (the LLM's may fall back)
        with tempfile.TemporaryDirectory() as tmp:
            where = Path(out_dir) if out_dir is not None else Path(tmp)
            where.mkdir(parents=True, exist_ok=True)
            for k, p in enumerate(chosen):
                log.info("frames %d/%d %s", k + 1, len(chosen), p.id)
                t0 = time.perf_counter()
                try:
                    result = self.generate(p, where, backend)
                except (GatewayError, RuntimeError) as exc:
                    if p.expect.get("error") == "either":
                        refused_ok.append(p.id)
                        continue
                    why, measured = [f"not generated: {exc}"], dict[str, Any]()
                else:
                    seconds.append(time.perf_counter() - t0)
                    planned_by.add(str(result["plan"].get("backend")))
                    try:
                        motion = motion_from_result(result, self.skeleton, self.thighs)
                    except FramesError as exc:
                        why, measured = [f"not measured: {exc}"], {}
                    else:
                        why, measured = check_frames(p.expect, motion, self.obstacles(p.scene))
                row = by.setdefault(p.category, {"prompts": 0, "right": 0})
                row["prompts"] += 1
                measures[p.id] = measured
                if why:
                    failures.append({"id": p.id, "category": p.category, "text": p.text, "why": why,
                                     "measured": measured})
                else:
                    row["right"] += 1
        for row in by.values():
            row["right_share"] = round(row["right"] / row["prompts"], 4)
        n = sum(r["prompts"] for r in by.values())
        right = sum(r["right"] for r in by.values())
        return {"prompts": n, "right": right, "right_share": round(right / n, 4) if n else 0.0, "by_category": by,
                "failures": failures, "refused_as_allowed": refused_ok, "measured": measures,
                "blend_method": self.blend_method, "backend": backend, "plan_backends": sorted(planned_by),
                "generate_s_median": round(statistics.median(seconds), 3) if seconds else None}


__all__ = ["FRAME_KEYS", "FrameLevel", "FramesError", "Motion", "check_frames", "displacement_in_start_frame",
           "final_turn_deg", "largest_excursion", "motion_from_result", "played_repetitions", "sampled_path_length",
           "travel_speed_frames", "wants_frames"]
