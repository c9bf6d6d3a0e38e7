"""The scheduler's plans of the 54 benchmark stories as JSON, and the differences between two runs.

    python scripts/compare_plans.py write OUT.json    # 108 plans: each story without and with the
                                                      # database's vocabulary and gait speeds
    python scripts/compare_plans.py diff A.json B.json

`diff` names every plan whose segments differ in what is played (kind, action, text, gait,
style, times, location, path, facing, speed, layers, duration source), and lists apart the
plans that differ only in where the story says it (story_span, source): a change of how a
sentence is read shows in the first list, a better or worse span in the second.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
MANIFESTS = [ROOT / "bench" / "stories" / "manifest.json", ROOT / "bench" / "stories" / "wide.json"]
SPAN_FIELDS = ("story_span", "source")


def write(out: Path) -> None:
    from evaluation.stories import load_scene
    from gateway.pipeline.factory import build_pipeline
    from gateway.settings import GatewaySettings

    pipeline = build_pipeline(GatewaySettings(gateway_mode="embedded"))
    vocabulary = pipeline.vocabulary()
    speeds = pipeline.stages.scheduler.gait_speeds  # type: ignore[attr-defined]
    scheduler = pipeline.stages.scheduler._scheduler  # type: ignore[attr-defined]  # its caption matcher
    plans: dict[str, Any] = {}
    for manifest in MANIFESTS:
        for story in json.loads(manifest.read_text())["stories"]:
            scene = load_scene(story["scene"])
            for tag, vocab, gait in (("plain", None, None), ("db", vocabulary, speeds)):
                try:
                    plan = scheduler.plan_story(story["text"], scene, "rules", vocab, gait)
                    plans[f"{story['id']}/{tag}"] = plan.model_dump(mode="json")
                except Exception as exc:  # noqa: BLE001 - an error is a plan's outcome too
                    plans[f"{story['id']}/{tag}"] = {"error": f"{type(exc).__name__}: {exc}"}
    out.write_text(json.dumps(plans, indent=1, sort_keys=True))
    print(f"{len(plans)} plans -> {out}")


def _strip(obj: Any) -> Any:  # noqa: ANN401 - JSON
    if isinstance(obj, dict):
        return {k: _strip(v) for k, v in obj.items() if k not in SPAN_FIELDS}
    if isinstance(obj, list):
        return [_strip(v) for v in obj]
    return obj


def _first_difference(a: Any, b: Any, where: str = "") -> str:  # noqa: ANN401 - JSON
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if a.get(k) != b.get(k):
                return _first_difference(a.get(k), b.get(k), f"{where}.{k}")
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            if x != y:
                return _first_difference(x, y, f"{where}[{i}]")
    return f"{where}: {json.dumps(a)[:160]} -> {json.dumps(b)[:160]}"


def diff(a_path: Path, b_path: Path) -> int:
    a, b = json.loads(a_path.read_text()), json.loads(b_path.read_text())
    played, spans = [], []
    for key in sorted(set(a) | set(b)):
        x, y = a.get(key), b.get(key)
        if x == y:
            continue
        if _strip(x) != _strip(y):
            played.append(f"{key}: {_first_difference(_strip(x), _strip(y))}")
        else:
            spans.append(f"{key}: {_first_difference(x, y)}")
    print(f"{len(a)} vs {len(b)} plans; {len(played)} differ in what is played, {len(spans)} in spans only")
    for line in played:
        print("PLAYED", line)
    for line in spans:
        print("SPAN  ", line)
    return 1 if played else 0


if __name__ == "__main__":
    if sys.argv[1:2] == ["write"]:
        write(Path(sys.argv[2]))
    elif sys.argv[1:2] == ["diff"]:
        sys.exit(diff(Path(sys.argv[2]), Path(sys.argv[3])))
    else:
        sys.exit(__doc__)
