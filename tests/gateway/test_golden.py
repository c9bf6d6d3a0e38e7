"""The golden NDJSON and BVH (tests/golden/) still come out of the real pipeline."""

from __future__ import annotations

from tests.golden import golden


def test_golden_ndjson_and_bvh_are_reproduced(real_pipeline) -> None:
    ndjson, bvh = golden.generate(real_pipeline)
    hint = "if the change is intended: .venv/bin/python -m tests.golden.golden (see tests/golden/README.md)"
    assert golden.NDJSON.is_file() and golden.BVH.is_file(), hint
    assert golden.diff_ndjson(golden.NDJSON.read_text(), ndjson) == [], hint
    assert golden.diff_bvh(golden.BVH.read_text(), bvh) == [], hint


def test_the_comparison_sees_a_real_change() -> None:
    text = golden.NDJSON.read_text()
    lines = text.splitlines()
    changed = "\n".join(lines[:-1] + [lines[-1].replace('"trajectory_error_m":', '"trajectory_error_m":1')])
    assert golden.diff_ndjson(text, changed)
    bvh = golden.BVH.read_text()
    head, motion = bvh.split("MOTION\n")
    rows = motion.splitlines()
    rows[5] = " ".join(str(float(v) + 1.0) for v in rows[5].split())
    assert golden.diff_bvh(bvh, head + "MOTION\n" + "\n".join(rows) + "\n")
