"""Writing the evaluation report: a Markdown page beside the paper's numbers, and PNG plots."""

from __future__ import annotations

import json
from pathlib import Path
from types import ModuleType

import numpy as np

from evaluation.story_report import scene_plots, stories_section

# The paper's trajectory-following table (AMASS, Table 1): (trajectory error, physics error), metres.
PAPER_TRAJECTORY = {
    "ours": {"wave": (0.156, 0.025), "circle": (0.249, 0.030), "square": (0.151, 0.020)},
    "gamma": {"wave": (2.306, 0.050), "circle": (1.951, 0.047), "square": (3.242, 0.058)},
}

# The paper's blending table (AMASS, Table 2 / ablation): L2P in metres per transition length.
PAPER_BLEND_L2P = {
    "pmt": {5: 0.167, 15: 0.402, 30: 0.728, 45: 1.030, 60: 1.296, 70: 1.506},
    "pmt_no_pg": {5: 0.224, 15: 0.459, 30: 0.806, 45: 1.129, 60: 1.396, 70: 1.630},
    "pmt_no_pg_no_dam": {5: 0.243, 15: 0.488, 30: 0.829, 45: 1.145, 60: 1.416, 70: 1.637},
}


def _plt() -> ModuleType:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_trajectories(traces: dict, out: Path) -> None:
    plt = _plt()
    fig, axes = plt.subplots(1, len(traces), figsize=(5 * len(traces), 5))
    for ax, (name, tr) in zip(np.atleast_1d(axes), traces.items(), strict=True):
        ax.plot(tr["target"][:, 0], tr["target"][:, 1], "k--", label="target")
        ax.plot(tr["hip"][:, 0], tr["hip"][:, 1], "C0", label="hip (generated)")
        ax.set_title(f"{name}: seen from above")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("z (m)")
        ax.set_aspect("equal")
        ax.legend(loc="best")
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)


def plot_errors(traces: dict, fps: float, out: Path) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 4))
    for name, tr in traces.items():
        ax.plot(np.arange(len(tr["error"])) / fps, tr["error"], label=name)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("distance target - hip (m)")
    ax.set_title("Per-frame trajectory error (first run of each path)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)


def plot_feet(trace: dict, fps: float, out: Path) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(10, 4))
    t = np.arange(trace["foot_heights"].shape[0]) / fps
    names = ["left ankle", "left toe", "right ankle", "right toe"]
    for k in range(trace["foot_heights"].shape[1]):
        ax.plot(t, trace["foot_heights"][:, k], f"C{k}", label=names[k])
        c = trace["contacts"][:, k]
        ax.fill_between(t, -0.02 - 0.01 * k, -0.01 - 0.01 * k, where=c, color=f"C{k}", alpha=0.6, step="mid")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("height above rest (m)")
    ax.set_title("Foot heights with detected contacts (bars below zero)")
    ax.legend(loc="upper right")
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)


def plot_blending(table: dict, out: Path) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for method, rows in table.items():
        if method == "ground_truth":
            continue
        lengths = sorted(int(k) for k in rows)
        ax.plot(lengths, [rows[str(n)]["l2p"] for n in lengths], marker="o", label=method)
    ax.set_xlabel("transition length (frames at 30 fps)")
    ax.set_ylabel("L2P (m)")
    ax.set_title("Blending error per transition length")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)


def write_report(out_dir: Path, results: dict, traces: dict, fps: float, story_traces: list | None = None) -> Path:
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "results.json").write_text(json.dumps(results, indent=1))
    plots = []
    if traces:
        plot_trajectories(traces, out_dir / "trajectories.png")
        plot_errors(traces, fps, out_dir / "trajectory_error.png")
        plot_feet(next(iter(traces.values())), fps, out_dir / "foot_contacts.png")
        plots += ["trajectories.png", "trajectory_error.png", "foot_contacts.png"]
    if results.get("blending"):
        plot_blending(results["blending"]["table"], out_dir / "blending.png")
        plots.append("blending.png")

    cfg = results["config"]
    lines = [
        "# StoryMotion evaluation report",
        "",
        f"Run: {cfg['date']} on {cfg['machine']}; seed {cfg['seed']}; mode {'quick' if cfg['quick'] else 'full'};",
        f"database {cfg['db_version']} ({cfg['db_frames']} frames); blend method for the pipeline runs: {cfg['method']};",
        f"took {results['seconds']:.0f} s. Reproduce with `{cfg['command']}`.",
        "",
        "The paper's numbers are on AMASS; ours are on the Bandai-Namco motion dataset (CC BY-NC 4.0,",
        "Kobayashi et al., arXiv:2306.08861), so they compare method behaviour, not the same data.",
        "",
    ]
    tf = results.get("trajectory")
    if tf:
        lines += [
            "## Trajectory following (plan -> match -> blend)",
            "",
            f"Paths as position-time pairs over 20 s (wave x = 2 sin t, z = t; circle of 5 m diameter; square of 5 m "
            f"side), {tf['starts']} seeded start poses drawn from the database. Trajectory error: mean ground distance "
            "between the target at time t and the hip at time t. Physics error: mean over frames of foot floating + "
            "penetration of the lowest foot joint relative to its planted height (motioncore.metrics).",
            "",
            "| path | trajectory error (m) | median (m) | physics error (m) | paper: ours traj / phys | paper: GAMMA traj / phys |",
            "| --- | --- | --- | --- | --- | --- |",
        ]
        for name, m in tf["paths"].items():
            po, pg = PAPER_TRAJECTORY["ours"][name], PAPER_TRAJECTORY["gamma"][name]
            lines.append(
                f"| {name} | {m['trajectory_error_m']:.3f} | {m['trajectory_error_median_m']:.3f} | "
                f"{m['physics_error_m']:.3f} | {po[0]:.3f} / {po[1]:.3f} | {pg[0]:.3f} / {pg[1]:.3f} |"
            )
        lines += [
            "",
            "![trajectories](trajectories.png)",
            "",
            "![error over time](trajectory_error.png)",
            "",
            "![foot heights](foot_contacts.png)",
            "",
        ]
    comp = results.get("composition")
    if comp:
        s = comp["summary"]
        lines += [
            "## Temporal action composition",
            "",
            f"{s['stories']} stories of five (action, style) pairs drawn from the database vocabulary with seed "
            f"{cfg['seed']}, 2.5 s each (12.5 s stories, as the paper's), written in plain English, planned by the "
            "embedded parser, matched and blended. A segment is correct when most frames of its requested time span "
            "come from clips carrying the requested label. The paper reports a user study instead (no numbers to "
            "set beside these).",
            "",
            "| measure | value |",
            "| --- | --- |",
            f"| segments scored | {s['segments']} |",
            f"| action accuracy | {s['action_accuracy']:.1%} |",
            f"| action + style accuracy | {s['action_style_accuracy']:.1%} |",
            f"| timing error of segment start/end, mean (median) | {s['timing_error_mean_s']} s ({s['timing_error_median_s']} s) |",
            f"| segments with no frame of the requested action | {s['missed_segments']} |",
            f"| foot sliding near transitions / inside clips | {s['transition_foot_sliding_mps']:.3f} / {s['inside_foot_sliding_mps']:.3f} m/s |",
            f"| jerk near transitions / inside clips | {s['transition_jerk_mps3']:.1f} / {s['inside_jerk_mps3']:.1f} m/s³ |",
            "",
            "Transition windows are +-7 frames around each pick boundary; 'inside' frames are more than 10 frames from",
            "every boundary. Foot sliding is the mean horizontal foot speed while in contact; jerk is the mean",
            "magnitude of the third derivative of world joint positions.",
            "",
        ]
        if comp.get("transitions_by_method"):
            lines += [
                f"Transition quality by blend method, on the first {min(s['stories'], 20)} of these stories:",
                "",
                "| method | foot sliding near transitions (m/s) | jerk near transitions (m/s³) | inside clips: sliding / jerk |",
                "| --- | --- | --- | --- |",
            ]
            for method, q in comp["transitions_by_method"].items():
                lines.append(
                    f"| {method} | {q['transition_foot_sliding_mps']:.3f} | {q['transition_jerk_mps3']:.1f} | "
                    f"{q['inside_foot_sliding_mps']:.3f} / {q['inside_jerk_mps3']:.1f} |"
                )
            lines.append("")
        for row in comp["stories"][:3]:
            lines += [
                f"- *{row['story']}*",
                f"  - planned: {', '.join(row['planned'])}",
                f"  - picked clips: {', '.join(row['picked'])}",
            ]
        lines.append("")
    bl = results.get("blending")
    if bl:
        table = bl["table"]
        lengths = sorted({int(n) for rows in table.values() for n in rows})
        lines += [
            "## Motion blending",
            "",
            f"Transitions of {', '.join(map(str, lengths))} frames in the middle of held-out windows "
            f"({bl['source']}); L2P: mean distance of global joint positions (m) per joint per frame; L2Q: mean "
            "distance of global quaternions; foot sliding: mean foot speed in contact (m/s).",
            "",
            "| method | "
            + " | ".join(f"L2P@{n}" for n in lengths)
            + " | "
            + " | ".join(f"L2Q@{n}" for n in lengths)
            + " |",
            "| --- | " + " | ".join("---" for _ in lengths * 2) + " |",
        ]
        for method, rows in table.items():
            if method == "ground_truth":
                continue
            lines.append(
                f"| {method} | "
                + " | ".join(f"{rows[str(n)]['l2p']:.3f}" for n in lengths)
                + " | "
                + " | ".join(f"{rows[str(n)]['l2q']:.3f}" for n in lengths)
                + " |"
            )
        lines += [
            "",
            "Paper (AMASS), L2P: "
            + "; ".join(f"{m}: " + ", ".join(f"{v:.3f}" for v in PAPER_BLEND_L2P[m].values()) for m in PAPER_BLEND_L2P),
            "",
            "![blending](blending.png)",
            "",
        ]
    if results.get("stories"):
        story_plots = scene_plots(story_traces or [], out_dir)
        plots += story_plots
        lines += stories_section(results["stories"], story_plots)
    lines += ["## Files", ""] + [f"- `{p}`" for p in plots + ["results.json"]]
    report = out_dir / "report.md"
    report.write_text("\n".join(lines) + "\n")
    return report
