"""What `storymotion plan` and `storymotion generate` read: the story (a file, stdin or
`--text`) and the scene (`--scene FILE`, `--scene-name NAME`, or neither: the open floor,
proto.v1.open_floor). One place, so both commands accept and refuse the same."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

from proto.v1.open_floor import open_floor_scene
from proto.v1.plan import Scene

# fail(type, message, field): reports the mistake in the command's format and exits
Fail = Callable[[str, str, str | None], NoReturn]


def read_story(story: Path | None, text: str | None, fail: Fail) -> str:
    """The story: the file `story` ('-': stdin) or the inline `text`, exactly one of them."""
    if (story is None) == (text is None):
        fail("validation_error", "give either a story file (or '-' for stdin) or --text \"...\"", "story")
    if text is not None:
        return text
    assert story is not None
    try:
        return sys.stdin.read() if str(story) == "-" else story.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        fail("invalid_input", f"Cannot read story file {story}: {exc}", "story")


def read_scene(scene: Path | None, scene_name: str | None, fail: Fail) -> Scene | str:
    """The scene: the JSON text of `scene`, the server's scene `scene_name` (examples/scenes and
    'open-floor'), or the open floor when neither is given."""
    if scene is not None and scene_name is not None:
        fail("validation_error", "give --scene FILE or --scene-name NAME, not both", "scene")
    if scene is not None:
        try:
            return scene.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            fail("invalid_input", f"Cannot read scene file {scene}: {exc}", "scene")
    if scene_name is None:
        return open_floor_scene()
    from gateway.scenes import SceneStore
    from gateway.settings import GatewaySettings

    store = SceneStore.from_dir(GatewaySettings().scenes_dir)
    try:
        return store.get(scene_name)
    except KeyError:
        fail("not_found", f"no scene named {scene_name!r}; known scenes: {', '.join(store.names())}", "scene_name")
