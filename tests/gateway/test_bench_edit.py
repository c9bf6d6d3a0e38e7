"""`storymotion bench edit --quick`: the benchmark runs, and every edit's prefix is the previous
result's bit for bit, its tail the full edited run's (the figures are the benchmark's business)."""

from __future__ import annotations

import json

from bench.bench_edit import QUICK_EDIT_AT_S, run_bench


def test_bench_edit_quick_keeps_every_prefix_and_prints_one_json_object(real_pipeline) -> None:
    result = run_bench(quick=True, pipeline=real_pipeline)
    json.dumps(result)  # one JSON object
    assert [e["t_s"] for e in result["edits"]] == list(QUICK_EDIT_AT_S)
    assert result["same_plan_edit_s"] > 0
    for edit in result["edits"]:
        assert edit["prefix_identical"] and edit["tail_identical"], edit
        assert 0 < edit["from_frame"] < result["frames"] and edit["changed_segment"] >= 1
        assert edit["frames_sent"] > 0
        # the full runs' own cost of the frames from from_frame on: part of a full run
        assert 0 < edit["full_tail_s"] <= edit["full_s"] and 0 < edit["full_tail_share"] <= 1
        assert edit["segment_start_s"] >= edit["t_s"]  # the edit is at t or the first segment after it
        assert edit["from_s"] <= edit["segment_start_s"]  # it restarts at (or before) the edited segment
        # per pair, in order: each edit's CPU beyond its own pair's full run's cost of the same frames
        assert len(edit["edit_cpu_runs_s"]) == len(edit["full_cpu_runs_s"]) == result["repeats"]
        assert len(edit["edit_minus_full_tail_cpu_runs_s"]) == result["repeats"]
