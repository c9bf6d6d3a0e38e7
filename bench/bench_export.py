"""Export benchmark: GLB writing and retargeting cost per minute of motion, against generation.

`storymotion bench export --json` prints
    {"motion_s", "frames", "generation_s", "generation_s_per_min",
     "glb": {"s_per_min", "share_of_generation", "bytes_per_min"},
     "retarget": {"<rig>": {"whole_s_per_min", "calls_of_30_s_per_min", "stream_s_per_min",
                            "share_of_generation"}},
     "glb_retargeted_s_per_min", "repeats", "blend_method", "machine"}
The story is examples/stories/park.txt in park.json through the embedded pipeline (models
loaded once, before timing): `generation_s` is the median wall time of a whole generation
(plan, picks, blending, resampling, metrics; the frames consumed as they come). Its native
frames are then exported: the GLB of the database skeleton with its body mesh and extras
(gateway.encoders.glb: motioncore.glb on pygltflib), and the retargeting to the server's rig
examples/rigs/mannequin.bvh (22 joints, Mixamo names; the cost grows with the joints), over
all frames at once, in calls of 30 frames (one per frames message), and as a generation does
it (gateway.rigs.retarget_events over the generation's 30-frame chunks: the first at once,
then 300 frames per call; `share_of_generation` is of this one). Times are medians of `repeats` runs; shares are of
the generation time, the target is under 5 %.
"""

from __future__ import annotations

import os
import platform
import statistics
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from motioncore import CANONICAL_FPS

if TYPE_CHECKING:
    from motioncore.body_mesh import BodyMesh
    from motioncore.retarget import Retargeter
    from motioncore.rig import Rig

ROOT = Path(__file__).resolve().parents[1]
STORY = (ROOT / "examples" / "stories" / "park.txt").read_text().strip()
CHUNK = 30


def _median_time(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def run_bench(repeats: int = 5) -> dict:
    from gateway.encoders.glb import glb_extras, rig_body
    from gateway.pipeline.factory import build_pipeline
    from gateway.rigs import read_rig, retarget_events
    from gateway.settings import GatewaySettings
    from gateway.validation import default_blend_method
    from motioncore.glb import motion_to_glb
    from motioncore.retarget import build_retargeter, retarget
    from proto.v1.frames import FrameChunk
    from proto.v1.gateway import GenerateRequest

    settings = GatewaySettings(gateway_mode="embedded")
    pipeline = build_pipeline(settings)
    method = default_blend_method(pipeline)
    request = GenerateRequest(story=STORY, scene_name="park", blend_method=method, format="json")

    captured: dict = {}

    def generate() -> None:
        chunks, picks = [], []
        with pipeline.start(request) as generation:
            for kind, payload in generation.events():
                if kind == "frames":
                    chunks.append(payload)
                elif kind == "pick":
                    picks.append(payload)
                elif kind == "done":
                    captured.update(generation=generation, chunks=chunks, picks=picks, done=payload)

    generate()  # warm-up (caches, first-use costs)
    generation_s = _median_time(generate, max(3, repeats // 2))
    chunks: list[FrameChunk] = captured["chunks"]
    rotations = np.concatenate([c.rotations for c in chunks]).astype(np.float64)
    root = np.concatenate([c.root_positions for c in chunks]).astype(np.float64)
    nframes = len(rotations)
    minutes = nframes / CANONICAL_FPS / 60.0
    source = pipeline.db.rig
    assert source is not None, "the database has no rig to export"
    extras = glb_extras(captured["generation"], captured["picks"], captured["done"])
    mesh = rig_body(source)
    sizes: list[int] = []

    def export(rig: Rig = source, rot: np.ndarray = rotations, pos: np.ndarray = root, body: BodyMesh = mesh) -> None:
        sizes.append(len(motion_to_glb(rig, rot, pos, CANONICAL_FPS, mesh=body, copyright=pipeline.db.attribution,
                                       extras=extras)))

    glb_s = _median_time(export, repeats)
    rigs = {"mannequin": read_rig((settings.rigs_dir / "mannequin.bvh").read_bytes(), "mannequin.bvh")[0]}
    out_retarget = {}
    retargeted: tuple[Rig, np.ndarray, np.ndarray] | None = None
    events: list[tuple[str, object]] = [("frames", c) for c in chunks] + [("done", captured["done"])]

    def in_calls(rt: Retargeter) -> list[tuple[np.ndarray, np.ndarray]]:
        return [retarget(rt, rotations[i:i + CHUNK], root[i:i + CHUNK]) for i in range(0, nframes, CHUNK)]

    def as_stream(rt: Retargeter) -> list[tuple[str, object]]:
        return list(retarget_events(iter(events), rt))

    for name, rig in rigs.items():
        rt = build_retargeter(source, rig, source_foot_rest_m=pipeline.db.rest_foot_heights_m)
        whole = _median_time(partial(retarget, rt, rotations, root), repeats)
        calls = _median_time(partial(in_calls, rt), repeats)
        stream = _median_time(partial(as_stream, rt), repeats)
        out_retarget[name] = {
            "whole_s_per_min": round(whole / minutes, 4),
            "calls_of_30_s_per_min": round(calls / minutes, 4),
            "stream_s_per_min": round(stream / minutes, 4),
            "share_of_generation": round(stream / generation_s, 4),
        }
        if retargeted is None:
            retargeted = (rig, *retarget(rt, rotations, root))
    assert retargeted is not None  # the loop ran: there is a rig
    rig, rrot, rroot = retargeted
    rmesh = rig_body(rig)
    glb_rt_s = _median_time(lambda: export(rig, rrot, rroot, rmesh), repeats)
    return {
        "motion_s": round(nframes / CANONICAL_FPS, 2),
        "frames": nframes,
        "generation_s": round(generation_s, 3),
        "generation_s_per_min": round(generation_s / minutes, 3),
        "glb": {
            "s_per_min": round(glb_s / minutes, 4),
            "share_of_generation": round(glb_s / generation_s, 4),
            "bytes_per_min": int(statistics.median(sizes[:repeats]) / minutes),
        },
        "retarget": out_retarget,
        "glb_retargeted_s_per_min": round(glb_rt_s / minutes, 4),
        "repeats": repeats,
        "blend_method": method,
        "machine": f"{os.cpu_count()}-core {platform.machine()} CPU, python {platform.python_version()}",
        "load_average": [round(x, 2) for x in os.getloadavg()],
    }
