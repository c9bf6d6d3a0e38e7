"""Speed of the blender: one 30-frame transition (r = 3, batch 1) and 60 transitions batched.

Times the whole `generate_transitions` call (canonicalisation, interpolation fill, encode, the
model's r iterations, decode) on real validation windows; medians over repeated runs, with the
blender's runtime (onnx or torch, BlenderSettings.blender_runtime) on the threads it was loaded
with. Also times the network alone and the baselines.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from functools import partial

import numpy as np

from services.blender.domain.blend import Blender
from services.blender.domain.transitions import generate_transitions
from services.blender.domain.windows import encode_windows
from services.blender.training.evaluate import _frames_from_db, sample_windows


def _median_ms(fn: Callable[[], object], repeats: int) -> float:
    fn()  # warm-up (allocations, kernel selection)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t) * 1000)
    return round(statistics.median(times), 2)


def bench_blend(blender: Blender, repeats: int = 30, method: str = "pmt", batched_repeats: int | None = None) -> dict:
    """batched_repeats: runs of the 60-transition batch (default max(5, repeats // 3))."""
    windows, _ = sample_windows(_frames_from_db(blender.db), 30, 60, seed=0)
    if len(windows) < 60:
        windows = (windows * (60 // max(len(windows), 1) + 1))[:60]
    one, sixty = windows[:1], windows[:60]
    one_ms = _median_ms(lambda: generate_transitions(method, one, blender.models, blender.iterations), repeats)
    sixty_ms = _median_ms(
        lambda: generate_transitions(method, sixty, blender.models, blender.iterations),
        max(5, repeats // 3) if batched_repeats is None else batched_repeats,
    )
    out: dict[str, object] = {
        "method": method,
        "iterations": blender.iterations,
        "runtime": str(blender.settings.blender_runtime),
        "threads": int(blender.settings.blender_threads),
        "repeats": repeats,
        "one_transition_ms": one_ms,
        "sixty_transitions_ms": sixty_ms,
    }
    model = blender.models.get(method)
    if model is not None:
        x, nm, nv, _, _ = encode_windows(one)
        out["one_transition_model_only_ms"] = _median_ms(lambda: model.infer(x, nm, nv, blender.iterations), repeats)
        out["parameters"] = blender.checkpoint_info.get("parameters")
    for base in ("interpolation", "inertialization"):
        out[f"{base}_one_transition_ms"] = _median_ms(partial(generate_transitions, base, one, blender.models), repeats)
    out["load_average_1min"] = round(__import__("os").getloadavg()[0], 2)
    out["targets"] = {"one_transition_ms": 15.0, "sixty_transitions_ms": 150.0}
    out["within_targets"] = one_ms < 15.0 and sixty_ms < 150.0
    return out


__all__ = ["bench_blend", "np"]
