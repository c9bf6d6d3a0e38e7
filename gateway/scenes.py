"""Named scenes the server holds: every `*.json` in settings.scenes_dir, validated at start-up,
and always the open floor (proto.v1.open_floor, 'open-floor') unless they name their own."""

from __future__ import annotations

import json
import logging
from pathlib import Path

from pydantic import ValidationError

from proto.v1.open_floor import OPEN_FLOOR_NAME, open_floor_scene
from proto.v1.plan import Scene

log = logging.getLogger("storymotion.gateway")


class SceneStore:
    def __init__(self, scenes: dict[str, Scene]) -> None:
        self._scenes = dict(scenes)
        self._scenes.setdefault(OPEN_FLOOR_NAME, open_floor_scene())  # every server holds it

    @classmethod
    def from_dir(cls, folder: Path) -> SceneStore:
        scenes: dict[str, Scene] = {}
        for path in sorted(Path(folder).glob("*.json")) if Path(folder).is_dir() else []:
            try:
                scene = Scene.model_validate(json.loads(path.read_text()))
            except (ValueError, ValidationError) as exc:
                log.warning("skipping scene file %s: %s", path, exc)
                continue
            scenes[scene.name] = scene
            scenes.setdefault(path.stem, scene)
        return cls(scenes)

    def names(self) -> list[str]:
        return sorted({s.name for s in self._scenes.values()})

    def get(self, name: str) -> Scene:
        return self._scenes[name]
