"""The transition-method registry: a method registered in one place is served by the blender."""

from __future__ import annotations

import typing

import numpy as np
import pytest

from proto.v1.blend import BlendMethod
from services.blender.domain import Blender, BlendError
from services.blender.domain.transition_methods import (
    TransitionMethod,
    get_method,
    learned_methods,
    method_names,
    register_method,
    unregister_method,
)


def hold_target(context_rot, context_root, target_rot, target_root, nmissing: int):
    """A toy method: every missing frame is the target's first frame (a cut at the start)."""
    return np.repeat(target_rot[:1], nmissing, axis=0), np.repeat(target_root[:1], nmissing, axis=0)


@pytest.fixture()
def toy_method():
    calls: list[int] = []

    def fill(context_rot, context_root, target_rot, target_root, nmissing: int):
        calls.append(nmissing)
        return hold_target(context_rot, context_root, target_rot, target_root, nmissing)

    register_method(TransitionMethod("hold_target", fill=fill))
    yield calls
    unregister_method("hold_target")


def test_the_wire_enum_names_the_built_in_methods() -> None:
    # proto.v1.blend.BlendMethod is the HTTP service's copy of the names; it must not drift
    assert sorted(typing.get_args(BlendMethod)) == sorted(method_names())
    assert set(learned_methods()) == {"pmt", "pmt_no_pg", "pmt_no_pg_no_dam"}
    assert get_method("inertialization").seamed and not get_method("interpolation").seamed


def test_a_registered_method_is_listed_checked_and_used(synth_db, settings, toy_method) -> None:
    blender = Blender(synth_db, None, settings)
    assert blender.methods == ["zero_velocity", "interpolation", "inertialization", "hold_target"]
    settings.blender_foot_lock = False  # compare the generated frames as the method made them
    blender = Blender(synth_db, None, settings)
    a, b = (synth_db.clip_motion(i, 0, 60) for i in (0, 3))
    chunks = blender.blend_frames([(0, a.rotations, a.root_positions), (0, b.rotations, b.root_positions)],
                                  "hold_target", 12)  # one segment: the requested length
    assert toy_method == [12]  # one junction, one window of 12 frames
    rot = np.concatenate([c.rotations for c in chunks])
    synthesized = np.concatenate([c.synthesized for c in chunks])
    assert synthesized.sum() == 12
    held = rot[synthesized]
    # the toy's output (every frame the same pose) is what the blender emitted there, not
    # interpolation's or another method's
    np.testing.assert_allclose(held, np.repeat(held[:1], 12, axis=0), atol=1e-6)
    other = np.concatenate([c.rotations for c in blender.blend_frames(
        [(0, a.rotations, a.root_positions), (1, b.rotations, b.root_positions)], "interpolation", 12)])
    assert not np.allclose(other[synthesized], held, atol=1e-3)


def test_unregistered_and_learned_without_checkpoint_are_refused(synth_db, settings, toy_method) -> None:
    blender = Blender(synth_db, None, settings)
    unregister_method("hold_target")
    with pytest.raises(BlendError, match="unknown method 'hold_target'") as err:
        blender.check("hold_target", 10)
    assert err.value.field == "method"
    register_method(TransitionMethod("hold_target", fill=hold_target))
    blender.check("hold_target", 10)
    with pytest.raises(BlendError, match="checkpoint"):
        blender.check("pmt", 10)


def test_an_entry_is_closed_form_or_learned_never_both() -> None:
    with pytest.raises(ValueError, match="exactly one"):
        TransitionMethod("nothing")
    with pytest.raises(ValueError, match="checkpoint"):
        TransitionMethod("net", mask_mode=learned_methods()["pmt"].mask_mode)
    with pytest.raises(ValueError, match="already registered"):
        register_method(TransitionMethod("interpolation", fill=hold_target))
