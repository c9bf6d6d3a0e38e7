"""Golden outputs: a fixed story, scene and seed through the real embedded pipeline.

The files story.ndjson and story.bvh beside this module are the expected output; the test
(tests/gateway/test_golden.py) regenerates both and compares them, numbers to a tolerance
(float32 arithmetic may differ in the last digits between machines), everything else
exactly. When a change of output is intended, update them and commit the diff:

    .venv/bin/python -m tests.golden.golden        # rewrites tests/golden/story.{ndjson,bvh}
"""

from __future__ import annotations

import json
import math
from pathlib import Path

HERE = Path(__file__).resolve().parent
NDJSON = HERE / "story.ndjson"
BVH = HERE / "story.bvh"
REQUEST = {
    "story": "He walks to the fountain. He waves his right hand for three seconds.",
    "scene_name": "park",
    "seed": 7,
    "fps": 30.0,
    # A classical transition: the golden output then does not move each time the blender's
    # model is retrained (its own tests cover the model); everything else is the product path.
    "blend_method": "inertialization",
    "backend": "rules",
}
ATOL = 2e-3  # metres / quaternion components / similarity; BVH angles get ATOL_DEG
ATOL_DEG = 0.05


def generate(pipeline) -> tuple[str, str]:  # gateway Pipeline
    """(NDJSON text, BVH text) of the golden request."""
    from gateway.encoders import ENCODERS
    from proto.v1.gateway import GenerateRequest

    out = {}
    for fmt in ("ndjson", "bvh"):
        with pipeline.start(GenerateRequest(**REQUEST, format=fmt)) as generation:
            out[fmt] = b"".join(ENCODERS[fmt](generation)).decode()
    return out["ndjson"], out["bvh"]


def _close(a, b, path: str, atol: float) -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            return [f"{path}: keys {sorted(a)} != {sorted(b)}"]
        return [d for k in a for d in _close(a[k], b[k], f"{path}.{k}", atol)]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: length {len(a)} != {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True)) for d in _close(x, y, f"{path}[{i}]", atol)]
    if isinstance(a, float) or isinstance(b, float):
        if isinstance(a, (int, float)) and isinstance(b, (int, float)) and math.isclose(a, b, abs_tol=atol):
            return []
        return [f"{path}: {a} != {b}"]
    return [] if a == b else [f"{path}: {a!r} != {b!r}"]


def diff_ndjson(expected: str, got: str, limit: int = 10) -> list[str]:
    e = [json.loads(line) for line in expected.splitlines() if line.strip()]
    g = [json.loads(line) for line in got.splitlines() if line.strip()]
    if [m["type"] for m in e] != [m["type"] for m in g]:
        return [f"message kinds differ: {[m['type'] for m in e][:8]}... != {[m['type'] for m in g][:8]}..."]
    diffs = [d for i, (a, b) in enumerate(zip(e, g, strict=True)) for d in _close(a, b, f"line {i + 1}", ATOL)]
    return diffs[:limit]


def diff_bvh(expected: str, got: str, limit: int = 10) -> list[str]:
    e_head, e_motion = expected.split("MOTION\n", 1)
    g_head, g_motion = got.split("MOTION\n", 1)
    if e_head != g_head:
        return ["hierarchy differs"]
    e_lines, g_lines = e_motion.splitlines(), g_motion.splitlines()
    if e_lines[:2] != g_lines[:2] or len(e_lines) != len(g_lines):
        return [f"motion header or length differs: {e_lines[:2]} ({len(e_lines)}) != {g_lines[:2]} ({len(g_lines)})"]
    diffs = []
    for i, (a, b) in enumerate(zip(e_lines[2:], g_lines[2:], strict=True)):
        av, bv = [float(v) for v in a.split()], [float(v) for v in b.split()]
        # An Euler angle may wrap by 360 degrees for the same rotation.
        bad = [
            j
            for j, (x, y) in enumerate(zip(av, bv, strict=False))
            if abs((x - y + 180) % 360 - 180) > ATOL_DEG and abs(x - y) > ATOL_DEG
        ]
        if len(av) != len(bv) or bad:
            diffs.append(f"frame {i}: channels {bad[:5]} differ")
    return diffs[:limit]


def main() -> None:
    from gateway.pipeline.factory import build_pipeline
    from gateway.settings import GatewaySettings

    ndjson, bvh = generate(build_pipeline(GatewaySettings(gateway_mode="embedded")))
    NDJSON.write_text(ndjson)
    BVH.write_text(bvh)
    print(f"wrote {NDJSON} ({len(ndjson)} bytes) and {BVH} ({len(bvh)} bytes)")


if __name__ == "__main__":
    main()
