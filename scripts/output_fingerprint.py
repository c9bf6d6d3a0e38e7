"""Fingerprints of what the product writes, to show that a refactor leaves the output alone.

Generates the demo story (examples/stories/park.txt in examples/scenes/park.json) and every
story of the story benchmark (bench/stories/manifest.json and wide.json, all splits) through
the embedded production pipeline, seed 0, and prints one JSON object: the sha256 of each BVH
and each JSON result (with the fields that name a run rather than its motion removed: the
result id and timings). Run it before and after a change and diff the two objects:

    .venv/bin/python scripts/output_fingerprint.py > before.json
    ... change ...
    .venv/bin/python scripts/output_fingerprint.py > after.json
    .venv/bin/python scripts/output_fingerprint.py --diff before.json after.json

`--stories N` takes the first N stories of each manifest (a quick look); `--keep DIR` keeps the
files so that a difference can be read.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MANIFESTS = (ROOT / "bench/stories/manifest.json", ROOT / "bench/stories/wide.json")
# Fields of a JSON result that differ between two runs of the same motion.
VOLATILE = {"id", "result_id", "seconds", "elapsed_s", "created_at", "timings", "timing_s"}


def _stable(obj):  # noqa: ANN001, ANN202 - any JSON value
    if isinstance(obj, dict):
        return {k: _stable(v) for k, v in sorted(obj.items()) if k not in VOLATILE}
    if isinstance(obj, list):
        return [_stable(v) for v in obj]
    return obj


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def fingerprint(count: int | None, keep: Path | None) -> dict:
    from evaluation.stages import load_stages
    from evaluation.stories import generate, load_scene, load_stories
    from motioncore import CANONICAL_FPS
    from proto.v1.gateway import GenerateRequest

    stages = load_stages()
    runs = [("demo", (ROOT / "examples/stories/park.txt").read_text(),
             json.loads((ROOT / "examples/scenes/park.json").read_text()))]
    for manifest in MANIFESTS:
        for story in load_stories("all", count, manifest):
            runs.append((story.id, story.text, load_scene(story.scene)))
    out: dict[str, dict] = {}
    with tempfile.TemporaryDirectory(prefix="storymotion-fingerprint-") as tmp:
        folder = keep if keep is not None else Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        for name, text, scene in runs:
            request = GenerateRequest(story=text, scene=scene, seed=0, fps=CANONICAL_FPS)
            try:
                result, bvh = generate(stages.pipeline, request, folder, name)
            except Exception as exc:  # noqa: BLE001 - a failing story is part of the fingerprint
                out[name] = {"error": str(exc)}
                continue
            out[name] = {
                "bvh": _sha(bvh.read_bytes()),
                "json": _sha(json.dumps(_stable(result), sort_keys=True).encode()),
            }
            print(f"{name}: {out[name]['bvh'][:12]}", file=sys.stderr)
    return {"db_version": stages.db.version, "stories": out}


def diff(before: dict, after: dict) -> dict:
    a, b = before["stories"], after["stories"]
    changed = sorted(k for k in a.keys() & b.keys() if a[k] != b[k])
    bvh_changed = sorted(k for k in a.keys() & b.keys() if a[k].get("bvh") != b[k].get("bvh"))
    same_set = a.keys() == b.keys() and before["db_version"] == after["db_version"]
    return {
        "identical": not changed and same_set,
        "bvh_identical": not bvh_changed and same_set,
        "stories": len(a),
        "changed": changed,
        "bvh_changed": bvh_changed,
        "only_before": sorted(a.keys() - b.keys()),
        "only_after": sorted(b.keys() - a.keys()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stories", type=int, default=None, help="only the first N stories of each manifest")
    parser.add_argument("--keep", type=Path, default=None, help="keep the BVH and JSON files in this folder")
    parser.add_argument("--diff", nargs=2, type=Path, metavar=("BEFORE", "AFTER"), help="compare two fingerprints")
    args = parser.parse_args()
    if args.diff:
        report = diff(*(json.loads(p.read_text()) for p in args.diff))
        print(json.dumps(report))
        sys.exit(0 if report["identical"] else 1)
    print(json.dumps(fingerprint(args.stories, args.keep)))


if __name__ == "__main__":
    main()
