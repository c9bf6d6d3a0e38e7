"""Top-down plots of the story benchmark, one per scene: obstacles (and their 0.15 m growth),
places, and per story the plan re-timed onto the generated timeline (dashed) and the hip
(solid), hip frames inside a grown obstacle marked with crosses. Axes (x, z), metres."""

from __future__ import annotations

from pathlib import Path
from types import ModuleType

import numpy as np

from evaluation.story_metrics import OBSTACLE_GROWTH_M


def _plt() -> ModuleType:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _draw_scene(ax, scene: dict) -> None:  # noqa: ANN001 - matplotlib Axes
    from matplotlib.patches import Circle, Polygon

    from services.scheduler.domain.obstacles import shape_of

    for obs in scene.get("obstacles", []):
        shape = shape_of(obs)  # any kind: drawn as the discs and polygons it is made of
        for x, z, r in shape.discs():
            ax.add_patch(Circle((x, z), r, color="0.6"))
            ax.add_patch(Circle((x, z), r + OBSTACLE_GROWTH_M, fill=False, ls=":", color="0.4"))
        for poly in shape.polygons():
            ax.add_patch(Polygon(np.asarray(poly), closed=True, color="0.6"))
    lo, hi = scene["bounds"]["min"], scene["bounds"]["max"]
    ax.plot([lo[0], hi[0], hi[0], lo[0], lo[0]], [lo[1], lo[1], hi[1], hi[1], lo[1]], color="0.3", lw=1)
    for loc in scene["locations"]:
        x, z = loc["position"]
        ax.plot(x, z, "k^", ms=5)
        ax.annotate(loc["name"], (x, z), textcoords="offset points", xytext=(3, 3), fontsize=7)


def plot_scene(scene: dict, traces: list, out: Path) -> None:  # evaluation.stories.StoryTrace
    plt = _plt()
    lo, hi = scene["bounds"]["min"], scene["bounds"]["max"]
    width = 10.0
    fig, ax = plt.subplots(figsize=(width, width * (hi[1] - lo[1]) / (hi[0] - lo[0]) + 0.6))
    _draw_scene(ax, scene)
    for k, tr in enumerate(traces):
        color = f"C{k % 10}"
        ax.plot(tr.plan_xz[:, 0], tr.plan_xz[:, 1], "--", color=color, lw=1)
        ax.plot(tr.hip_xz[:, 0], tr.hip_xz[:, 1], "-", color=color, lw=1.3, label=tr.id)
        hit = tr.obstacle_frames
        if hit.any():
            ax.plot(tr.hip_xz[hit, 0], tr.hip_xz[hit, 1], "x", color=color, ms=4)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_title(f"{scene['name']}: plan (dashed) and hip (solid) seen from above; x = hip inside an obstacle")
    if traces:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)


def plot_scenes(scenes: dict[str, dict], traces: list, out_dir: Path) -> list[str]:
    """One `stories-<scene>.png` per scene that has traces; the file names."""
    out_dir.mkdir(parents=True, exist_ok=True)
    names = []
    for name, scene in sorted(scenes.items()):
        mine = [t for t in traces if t.scene == name]
        if not mine:
            continue
        file = f"stories-{name}.png"
        plot_scene(scene, mine, out_dir / file)
        names.append(file)
    return names
