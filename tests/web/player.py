"""Steps shared by the browser tests: drive the page and read window.storymotion."""

from __future__ import annotations

import math
from typing import Any

STATE = """() => {
  const s = window.storymotion;
  return {status: s.status, framesReceived: s.framesReceived, nframes: s.nframes, complete: s.complete,
          done: s.done, playing: s.playing, currentFrame: s.currentFrame, lastError: s.lastError,
          view3d: s.view3d, view3dError: s.view3dError, segment: s.segment};
}"""


def open_player(page: Any, url: str, timeout_ms: float = 20_000) -> dict:
    page.goto(url)
    page.wait_for_function(
        "window.storymotion && window.storymotion.status !== 'loading' && window.storymotion.scene",
        timeout=timeout_ms,
    )
    return page.evaluate(STATE)


def generate(page: Any, story: str, scene: str = "park", timeout_ms: float = 30_000, blend: str = "pmt") -> dict:
    """Type the story, press Generate, wait until the stream is done; returns the state."""
    page.select_option("#blend", blend)
    page.select_option("#scene-select", scene)
    page.wait_for_function(f"window.storymotion.scene && window.storymotion.scene.name === {scene!r}")
    page.fill("#story", story)
    page.click("#generate")
    page.wait_for_function(
        "window.storymotion.done || window.storymotion.status === 'error'", timeout=timeout_ms
    )
    return page.evaluate(STATE)


def plan_position_at(plan: dict, t_s: float) -> tuple[float, float]:
    """S(t) of proto/v1/plan.py: the active segment's path sample at t (nearest)."""
    segs = plan["segments"]
    seg = next((s for s in segs if s["start_s"] <= t_s < s["end_s"]), segs[-1])
    if seg["kind"] == "action" or len(seg["path"]) == 1:
        x, z = seg["path"][0]
    else:
        k = min(len(seg["path"]) - 1, max(0, round((t_s - seg["start_s"]) * plan["fps"])))
        x, z = seg["path"][k]
    return float(x), float(z)


def path_length(points: list[list[float]]) -> float:
    return sum(math.dist(a, b) for a, b in zip(points, points[1:], strict=False))


def deviation_from_plan(page: Any) -> dict:
    """Per-frame ground distance between the hips and S(t), plus distances travelled."""
    plan = page.evaluate("window.storymotion.plan")
    roots = page.evaluate("window.storymotion.rootPositions()")
    fps = page.evaluate("window.storymotion.nframes") and plan["fps"]
    dists = [math.dist((r[0], r[2]), plan_position_at(plan, k / fps)) for k, r in enumerate(roots)]
    planned = sum(path_length(s["path"]) for s in plan["segments"] if s["kind"] == "locomotion")
    walked = path_length([[r[0], r[2]] for r in roots])
    end = plan["segments"][-1]["path"][-1]
    return {
        "plan": plan,
        "roots": roots,
        "median_m": sorted(dists)[len(dists) // 2],
        "mean_m": sum(dists) / len(dists),
        "max_m": max(dists),
        "planned_m": planned,
        "walked_m": walked,
        "end_error_m": math.dist((roots[-1][0], roots[-1][2]), end),
        "start_error_m": math.dist((roots[0][0], roots[0][2]), plan["start_position"]),
    }
