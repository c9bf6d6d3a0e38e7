"""The scene a story gets when it names none: an open floor.

Defined once here, where the scheduler (a PlanRequest without a scene), the gateway (a
GenerateRequest without one, and the named scene "open-floor" in GET /v1/scenes) and the CLI
all read it. A 100 m x 100 m square of floor centred on the origin, no obstacles; the
character starts at the origin (0, 0) facing +Z (facing 0 degrees). It has no named places:
a story in it moves relative to the character ("walks 2 m forward", "walks back to where it
started"); a place it names is an unknown location.
"""

from __future__ import annotations

from proto.v1.plan import Scene, SceneBounds, SceneStart

OPEN_FLOOR_NAME = "open-floor"
# Half the side of the square floor, metres: every relative move of a story up to 50 m from
# the start fits, and the scheduler's bound on scene area (1 km^2) is far away.
OPEN_FLOOR_HALF_SIZE_M = 50.0


def open_floor_scene() -> Scene:
    """A fresh copy of the open floor (callers may not share a mutable model)."""
    h = OPEN_FLOOR_HALF_SIZE_M
    return Scene(
        name=OPEN_FLOOR_NAME,
        description=f"An open floor, {2 * h:g} m x {2 * h:g} m, no obstacles; the character starts at "
        "the origin facing +Z. The scene of a story that names none.",
        bounds=SceneBounds(min=[-h, -h], max=[h, h]),
        start=SceneStart(position=[0.0, 0.0], facing=0.0),
        locations=[],
        obstacles=[],
    )


__all__ = ["OPEN_FLOOR_HALF_SIZE_M", "OPEN_FLOOR_NAME", "open_floor_scene"]
