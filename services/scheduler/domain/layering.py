"""Two motions at the same time ("waves while walking", "claps while standing") as one Step:
the locomotion's steps carrying the gesture as their upper-body layer (Step.layer; retrieval
blends it per joint above the spine), or a gesture performed standing."""

from __future__ import annotations

from dataclasses import replace

from services.scheduler.domain.steps import Step

LAYER_BASES = ("relative", "wander", "locomotion", "circle")  # the Step kinds a gesture can ride on


def layer_steps(a: list[Step], b: list[Step]) -> list[Step] | None:
    """Two verbs' steps performed at the same time ("A while B", either order) as one. None when
    they are not one locomotion (or a standing) and one gesture, e.g. two gestures or a turn and
    a gesture: the caller plays them one after the other and says so."""
    def moving(g: list[Step]) -> bool:
        return any(s.kind in LAYER_BASES for s in g) and all(s.kind in (*LAYER_BASES, "stand", "turn") for s in g)

    def gesture_of(g: list[Step]) -> bool:
        return all(s.kind == "action" for s in g)

    def standing(g: list[Step]) -> bool:
        return all(s.kind == "stand" for s in g)

    if (standing(a) and gesture_of(b)) or (standing(b) and gesture_of(a)):
        # "stands in place while raising the left hand": the gesture, performed standing, as long
        # as the standing when that is stated
        stand, act = (a, b) if standing(a) else (b, a)
        held = stand[0].duration_s
        return [replace(s, duration_s=held / len(act)) if held is not None and s.duration_s is None else s
                for s in act]
    if moving(a) and gesture_of(b):
        move, act = a, b
    elif moving(b) and gesture_of(a):
        move, act = b, a
    else:
        return None
    return [replace(s, layer=act[0]) if s.kind in LAYER_BASES else s for s in move]
