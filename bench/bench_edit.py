"""Edit benchmark: regenerate after an edit at t seconds vs a full run, and the prefix bit-identical.

`storymotion bench edit --json` prints
    {"motion_s", "segments", "frames", "blend_method", "repeats", "format",
     "edits": [{"t_s", "segment", "segment_start_s", "changed_segment", "from_frame", "prefix_identical",
                "tail_identical", "full_s", "edit_s", "ratio", "target_ratio", "target_s", "meets_target",
                "frames_sent", "full_tail_s", "full_tail_share", "edit_minus_full_tail_s", ...}],
     "same_plan_edit_s", "stages_alone",
     "machine"}
The plan is a plan input built in code from coordinates in examples/scenes/park.json (walks and
runs to targets, gestures, a walk about), as long as `motion_s` (600 s; --quick: 40 s with edits
at 10 and 25 s). It is generated once (the previous result, NDJSON as a client streams it); then
for each edit time t the first input segment that starts at or after t (`segment_start_s`, as
generated) is changed (an action lasts one second longer, a locomotion swaps walk and run) and,
side by side in this process, the edited plan is
generated in full and as an edit (`previous`: the first result's plan, seed and content hash),
`repeats` times each, alternating; times are medians of the wall time to the last byte of the
NDJSON stream; `stages_alone` times the plan, retrieval and blending of the first plan once each,
alone (what an edit recomputes for its prefix). prefix_identical: the first result's frames
before `from_frame` equal the full edited run's; tail_identical: the edit's frames equal the
full run's from `from_frame` on. The target is
edit_s <= (motion_s - t) / motion_s * full_s + 0.1 s, motion_s as generated; `*_cpu_s`,
`cpu_ratio` and `meets_target_cpu` state the same on the process's CPU time. The target
assumes a run costs the same for every second of motion; `full_tail_s` (and `_cpu_s`,
`_share`) is what the full runs themselves spent from the message carrying frame `from_frame`
to their end, so `edit_minus_full_tail_s` is what the edit pays beyond the same frames made by
a full run (its planning, opening the streams, the done message: `same_plan_edit_s` times an
edit that changes nothing). `*_cpu_runs_s` and `edit_minus_full_tail_cpu_runs_s` give the same per
pair, in order (an extra that only one pair or the first pair pays is the machine or a warm-up,
one every pair pays is the edit's); `load_average` (1 min, at the start and the end) and
`steal_share` (the share of the machine's CPU time the hypervisor gave to others, Linux only) say
how far the CPU figures can be trusted.
"""

from __future__ import annotations

import gc
import json
import os
import platform
import statistics
import sys
import time
from typing import Any

from motioncore import CANONICAL_FPS

MOTION_S = 600.0
EDIT_AT_S = (50.0, 300.0, 550.0)
QUICK_MOTION_S = 40.0
QUICK_EDIT_AT_S = (10.0, 25.0)
# ground targets (x, z) in the park, clear of its obstacles; no place names, no prose
TARGETS = ((4.0, -6.0), (-8.0, -10.0), (10.0, -12.0), (12.0, 2.0), (-3.0, -6.0), (-13.0, 0.0), (0.0, 12.0))
GESTURES = ("wave-right-hand", "bow", "dance-short", "raise-up-both-hands", "call")


def build_plan(motion_s: float, scheduler, scene) -> dict:  # noqa: ANN001 - the gateway's SchedulerClient, Scene
    """A plan input of about `motion_s` seconds (planned with the database's gait speeds, as the
    gateway plans it), cycling through TARGETS and GESTURES."""
    from proto.v1.plan_input import PlanInput

    segments: list[dict] = []
    k = 0
    while True:
        target = TARGETS[k % len(TARGETS)]
        segments.append({"kind": "locomotion", "action": "run" if k % 3 == 2 else "walk", "target": list(target)})
        segments.append({"kind": "action", "action": GESTURES[k % len(GESTURES)], "duration_s": 3.0})
        if k % 4 == 3:
            segments.append({"kind": "locomotion", "action": "walk", "duration_s": 4.0})
        k += 1
        # planned after every cycle: the plan stops within one cycle (about 10 s) of motion_s
        timed = scheduler.plan_input(PlanInput.model_validate({"segments": segments}), scene, None)
        if timed.duration_s >= motion_s:
            return {"segments": segments}


CPU_S: list[float] = []  # the process's CPU seconds of each _stream call, in order
# per _stream call, in order: (frames handed to the encoder, wall s, CPU s since the start) after
# each encoded message, so a full run's own cost of the frames from an edit's from_frame on is known
PROGRESS: list[list[tuple[int, float, float]]] = []


def _stream(pipeline, payload: dict) -> tuple[float, list[dict], dict]:  # noqa: ANN001 - Pipeline
    """Wall time of an NDJSON generation to its last byte; its frames and done message (its
    CPU time, all threads, is appended to CPU_S: on a shared machine it drifts less than wall time;
    its progress to PROGRESS)."""
    from gateway.encoders import ENCODERS
    from proto.v1.gateway import GenerateRequest

    # as timeit does: the cyclic collector off while timed, run before each, so a full
    # collection (0.5-1 s, 1-3 per run) lands in no run and the ratio is the code's
    gc.collect()
    gc.disable()
    progress: list[tuple[int, float, float]] = []
    try:
        t0, c0 = time.perf_counter(), time.process_time()
        with pipeline.start(GenerateRequest.model_validate({**payload, "format": "ndjson"})) as generation:
            parts = []
            for part in ENCODERS["ndjson"](generation):
                parts.append(part)
                progress.append((generation.frames_sent, time.perf_counter() - t0, time.process_time() - c0))
            body = b"".join(parts)
        elapsed = time.perf_counter() - t0
        CPU_S.append(time.process_time() - c0)
        PROGRESS.append(progress)
    finally:
        gc.enable()
    lines = [json.loads(x) for x in body.splitlines()]
    if lines[-1]["type"] != "done":
        raise RuntimeError(f"generation failed: {lines[-1]}")
    return elapsed, [f for m in lines if m["type"] == "frames" for f in m["frames"]], lines[-1]


def _stage_split(pipeline, payload: dict) -> dict[str, float]:  # noqa: ANN001 - Pipeline
    """Seconds of each stage of one full generation, run alone: where an edit's recomputed prefix goes."""
    from gateway.pipeline.stages import BlendSegment
    from gateway.validation import check_request
    from proto.v1.gateway import GenerateRequest

    request = GenerateRequest.model_validate({**payload, "format": "ndjson"})
    t0 = time.perf_counter()
    plan = check_request(pipeline, request).plan
    t1 = time.perf_counter()
    stream = pipeline.stages.retrieval.match(plan, request.seed)
    picks = list(stream)
    stream.close()
    t2 = time.perf_counter()
    segments = (BlendSegment(clip=p.clip, segment_index=p.segment_index) for p in picks)
    for _ in pipeline.stages.blender.blend(segments, request.blend_method, pipeline.settings.transition_frames):
        pass
    t3 = time.perf_counter()
    return {"plan_s": round(t1 - t0, 3), "retrieval_s": round(t2 - t1, 3), "blend_s": round(t3 - t2, 3)}


def _since_frame(progress: list[tuple[int, float, float]], n: int, wall_s: float, cpu_s: float) -> tuple[float, float]:
    """A full run's wall and CPU seconds from the message that first carries output frame n to
    its end: what the same run spent on the frames an edit from n remakes (and on its done message)."""
    for sent, w, c in progress:
        if sent > n:
            return wall_s - w, cpu_s - c
    return 0.0, 0.0


def _cpu_ticks() -> tuple[int, int] | None:
    """(all, steal) CPU ticks of the machine so far (/proc/stat), None where there is none."""
    try:
        with open("/proc/stat") as f:
            fields = [int(x) for x in f.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    return sum(fields[:8]), (fields[7] if len(fields) > 7 else 0)


def _load() -> float | None:
    try:
        return round(os.getloadavg()[0], 2)
    except OSError:
        return None


def _source(seg: dict) -> int:
    return int(seg["source"].split("[")[1].rstrip("]"))


def _edit(plan: dict, timed_plan: dict, t_s: float) -> tuple[dict, int, float]:
    """The plan with the first input segment that starts at or after t (as generated) changed;
    that input segment's index and its start (s)."""
    firsts: dict[int, dict] = {}
    for seg in timed_plan["segments"]:
        firsts.setdefault(_source(seg), seg)
    i, seg = next((i, seg) for i, seg in sorted(firsts.items()) if seg["start_s"] >= t_s)
    edited = json.loads(json.dumps(plan))
    item = edited["segments"][i]
    if item["kind"] == "action":
        item["duration_s"] = float(item.get("duration_s") or 3.0) + 1.0
    else:
        item["action"] = "run" if item.get("action", "walk") == "walk" else "walk"
    return edited, i, float(seg["start_s"])


def _park() -> dict:
    from pathlib import Path

    return json.loads((Path(__file__).resolve().parents[1] / "examples" / "scenes" / "park.json").read_text())


def run_bench(quick: bool = False, repeats: int = 3, pipeline=None) -> dict[str, Any]:  # noqa: ANN001 - Pipeline
    """`pipeline`: an embedded Pipeline already loaded (the test's); None builds one."""
    from gateway.pipeline.factory import build_pipeline
    from gateway.settings import GatewaySettings
    from gateway.validation import default_blend_method
    from proto.v1.plan import Scene

    load_start, ticks_start = _load(), _cpu_ticks()
    motion_s, edit_at = (QUICK_MOTION_S, QUICK_EDIT_AT_S) if quick else (MOTION_S, EDIT_AT_S)
    repeats = 1 if quick else repeats
    if pipeline is None:
        pipeline = build_pipeline(GatewaySettings(gateway_mode="embedded"))
    method = default_blend_method(pipeline)
    plan = build_plan(motion_s, pipeline.stages.scheduler, Scene.model_validate(_park()))
    base = {"plan": plan, "scene_name": "park", "seed": 0, "blend_method": method}
    print(f"bench edit: {len(plan['segments'])} input segments, generating the first result", file=sys.stderr)
    _, first_frames, first_done = _stream(pipeline, base)
    previous = {"plan": first_done["input_plan"], "seed": 0, "content_hash": first_done["content_hash"]}
    motion_s = len(first_frames) / CANONICAL_FPS  # as generated (the plan's length is an estimate)
    edits = []
    for t_s in edit_at:
        edited, i, edit_start_s = _edit(plan, first_done["plan"], t_s)
        full_times, edit_times, full_cpu, edit_cpu = [], [], [], []
        full_progress: list[tuple[float, float, list]] = []
        full_frames: list[dict] = []
        edit_frames: list[dict] = []
        done: dict = {}
        for _ in range(repeats):  # alternating, so drift on the shared machine hits both alike
            s, full_frames, _ = _stream(pipeline, {**base, "plan": edited})
            full_times.append(s)
            full_cpu.append(CPU_S[-1])
            full_progress.append((s, CPU_S[-1], PROGRESS[-1]))
            s, edit_frames, done = _stream(pipeline, {**base, "plan": edited, "previous": previous})
            edit_times.append(s)
            edit_cpu.append(CPU_S[-1])
        n = int(done["from_frame"])
        full_s, edit_s = statistics.median(full_times), statistics.median(edit_times)
        # like for like: each full run's own cost from frame n on; an edit pays that and what any
        # run pays once (planning, opening the streams, the done message over the whole result)
        tails = [_since_frame(p, n, w, c) for w, c, p in full_progress]
        tail_s = statistics.median(t[0] for t in tails)
        tail_cpu_s = statistics.median(t[1] for t in tails)
        target_ratio = (motion_s - t_s) / motion_s
        target_s = target_ratio * full_s + 0.1
        edits.append({
            "t_s": t_s, "segment": i, "segment_start_s": round(edit_start_s, 3),
            "changed_segment": done["changed_segment"], "from_frame": n,
            "from_s": round(n / CANONICAL_FPS, 3),  # NDJSON at the native 30 fps
            "prefix_identical": first_frames[:n] == full_frames[:n],
            "tail_identical": edit_frames == full_frames[n:],
            "frames_sent": len(edit_frames), "full_s": round(full_s, 3), "edit_s": round(edit_s, 3),
            "ratio": round(edit_s / full_s, 3), "target_ratio": round(target_ratio, 3), "target_s": round(target_s, 3),
            "meets_target": edit_s <= target_s, "full_runs_s": [round(x, 3) for x in full_times],
            "edit_runs_s": [round(x, 3) for x in edit_times],
            # the same on CPU seconds of the process (medians)
            "full_cpu_s": round(statistics.median(full_cpu), 3), "edit_cpu_s": round(statistics.median(edit_cpu), 3),
            "cpu_ratio": round(statistics.median(edit_cpu) / statistics.median(full_cpu), 3),
            "meets_target_cpu": statistics.median(edit_cpu) <= target_ratio * statistics.median(full_cpu) + 0.1,
            # the full runs' own cost of the frames from n on (wall, CPU; medians) and their share
            "full_tail_s": round(tail_s, 3), "full_tail_cpu_s": round(tail_cpu_s, 3),
            "full_tail_share": round(tail_s / full_s, 3),
            "full_tail_cpu_share": round(tail_cpu_s / statistics.median(full_cpu), 3),
            "edit_minus_full_tail_s": round(edit_s - tail_s, 3),
            "edit_minus_full_tail_cpu_s": round(statistics.median(edit_cpu) - tail_cpu_s, 3),
            "full_cpu_runs_s": [round(x, 3) for x in full_cpu], "edit_cpu_runs_s": [round(x, 3) for x in edit_cpu],
            "edit_minus_full_tail_cpu_runs_s": [round(e - t[1], 3) for e, t in zip(edit_cpu, tails, strict=True)],
        })
        print(f"bench edit: t={t_s:g} s from frame {n}: edit {edit_s:.2f} s vs full {full_s:.2f} s", file=sys.stderr)
    split = _stage_split(pipeline, base)
    # an edit that changes nothing: what every edit pays for the whole result besides its tail
    same = [_stream(pipeline, {**base, "previous": previous})[0] for _ in range(repeats)]
    same_cpu = CPU_S[-repeats:]
    ticks_end = _cpu_ticks()
    steal = None
    if ticks_start is not None and ticks_end is not None and ticks_end[0] > ticks_start[0]:
        steal = round((ticks_end[1] - ticks_start[1]) / (ticks_end[0] - ticks_start[0]), 4)
    return {
        "stages_alone": split,
        "same_plan_edit_s": round(statistics.median(same), 3),
        "same_plan_edit_cpu_s": round(statistics.median(same_cpu), 3),
        "motion_s": round(len(first_frames) / CANONICAL_FPS, 2), "segments": len(first_done["plan"]["segments"]),
        "frames": len(first_frames), "blend_method": method, "repeats": repeats, "format": "ndjson",
        "quick": quick, "edits": edits, "load_average": [load_start, _load()], "steal_share": steal,
        "machine": f"{platform.machine()} CPU, python {platform.python_version()}",
    }


if __name__ == "__main__":
    print(json.dumps(run_bench(quick="--quick" in sys.argv)))
