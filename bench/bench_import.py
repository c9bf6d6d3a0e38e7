"""Benchmark: import a 50-file folder of a foreign rig (target: under a minute on 2 cores).

The folder is made in a temporary directory from the Bandai files at run time (nothing derived
is kept): Character Creator joint names, 60 fps, the hip height in the root OFFSET with small
root position channels, and a T-pose first frame, as a studio's exported library has. Prints
JSON: files, frames, the build's wall time and the conventions it detected.

    .venv/bin/python -m bench.bench_import [--files 50]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from motiondb.build import build_database
from motiondb.settings import DatabaseSettings
from motiondb.sources import list_sources, resolve_source
from tests.motiondb.variants import CHARACTER_CREATOR, original_motion, variant_text


def make_folder(mocap: Path, dest: Path, files: int) -> Path:
    takes = sorted((mocap / "bandai-1" / "data").glob("*.bvh"))[:files]
    lines = []
    for take in takes:
        motion = original_motion(take)
        text = variant_text(motion, names=CHARACTER_CREATOR, fps=60.0, root_height_in_offset=True, bind_pose=True)
        (dest / take.name).write_text(text)
        lines.append(json.dumps({"file": take.name, "captions": [take.stem.split("_")[1].replace("-", " ")]}))
    (dest / "captions.jsonl").write_text("\n".join(lines) + "\n")
    return dest


def run(files: int = 50) -> dict:
    mocap = resolve_source(None, DatabaseSettings())
    with tempfile.TemporaryDirectory(prefix="storymotion-bench-import-") as tmp:
        (Path(tmp) / "studio").mkdir()
        folder = make_folder(mocap, Path(tmp) / "studio", files)
        started = time.perf_counter()
        result = build_database(list_sources(folder, Path(tmp) / "cache"), Path(tmp) / "db")
        build_s = time.perf_counter() - started
        s = result.summary
        report = s["import"]
        return {
            "files": files, "clips": s["clips"], "frames": s["frames"], "skipped": len(s["skipped"]),
            "bytes": sum(p.stat().st_size for p in folder.glob("*.bvh")),
            "build_s": round(build_s, 2),
            "detected": {k: report[k] for k in ("up_axis", "unit", "root_offset", "source_fps", "bind_pose",
                                                "hip_height_m", "floor_height_m")},
        }


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--files", type=int, default=50)
    print(json.dumps(run(parser.parse_args().files)))
