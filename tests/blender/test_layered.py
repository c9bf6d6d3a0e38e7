"""The layered blend per joint (services/blender/domain/layered.py)."""

from __future__ import annotations

import numpy as np
import pytest

from motioncore.rotations import quat_angle_between, quat_normalize
from services.blender.domain.layered import layered_rotations, loop_indices, upper_body_mask


def _random_quats(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    return quat_normalize(rng.normal(size=(*shape, 4)))


def test_mask_zero_is_the_base_and_one_is_the_layer_exactly() -> None:
    rng = np.random.default_rng(0)
    base, layer = _random_quats(rng, (7, 5)), _random_quats(rng, (7, 5))
    assert np.array_equal(layered_rotations(base, layer, np.zeros(5)), base)
    assert np.array_equal(layered_rotations(base, layer, np.ones(5)), layer)


def test_partial_weights_slerp_per_joint() -> None:
    rng = np.random.default_rng(1)
    base, layer = _random_quats(rng, (4, 3)), _random_quats(rng, (4, 3))
    out = layered_rotations(base, layer, np.array([0.0, 0.5, 1.0]))
    assert np.array_equal(out[:, 0], base[:, 0]) and np.array_equal(out[:, 2], layer[:, 2])
    half = quat_angle_between(base[:, 1], out[:, 1])
    whole = quat_angle_between(base[:, 1], layer[:, 1])
    np.testing.assert_allclose(half, whole / 2, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(out, axis=-1), 1.0, atol=1e-12)


def test_bad_shapes_and_weights_are_refused() -> None:
    q = _random_quats(np.random.default_rng(2), (3, 2))
    with pytest.raises(ValueError, match="mask"):
        layered_rotations(q, q, np.array([0.0, 1.5]))
    with pytest.raises(ValueError, match=r"\(T, J, 4\)"):
        layered_rotations(q, q[:2], np.zeros(2))


def test_loop_indices_wrap_the_layer_clip() -> None:
    assert loop_indices(7, 3, offset=2).tolist() == [2, 0, 1, 2, 0, 1, 2]
    with pytest.raises(ValueError):
        loop_indices(3, 0)


def test_upper_body_mask_of_the_database_skeleton(motion_db) -> None:
    sk = motion_db.skeleton
    mask = dict(zip(sk.joint_names, upper_body_mask(sk), strict=True))
    # the hips and the legs keep the locomotion (the feet keep the walk's contacts)
    for name, w in mask.items():
        if name == "Hips" or "Leg" in name or "Foot" in name or "Toes" in name:
            assert w == 0.0, name
        if "Arm" in name or "Hand" in name or name in ("Neck", "Head"):
            assert w == 1.0, name
    assert 0.0 < mask["Spine"] < 1.0  # the short blend up the spine chain
    assert mask["Chest"] == 1.0


def test_the_blender_layers_a_clip_and_names_a_bad_layer_field(motion_db, settings) -> None:
    from motioncore.rotations import quat_angle_between
    from proto.v1.blend import BlendSegment
    from proto.v1.common import ClipRef, LayerClip
    from services.blender.domain.blend import Blender
    from services.blender.domain.transitions import BlendError

    blender = Blender(motion_db, None, settings)
    walk = ClipRef(db_version=motion_db.version, clip_id=0, start=0, stop=40)
    layer = LayerClip(clip=ClipRef(db_version=motion_db.version, clip_id=1, start=0, stop=15), offset=5)
    plain = blender.materialise(BlendSegment(clip=walk, segment_index=0))
    layered = blender.materialise(BlendSegment(clip=walk, segment_index=0, layer=layer))
    mask = upper_body_mask(motion_db.skeleton)
    np.testing.assert_array_equal(layered.root, plain.root)
    np.testing.assert_array_equal(layered.rotations[:, mask == 0], plain.rotations[:, mask == 0])
    action = blender.materialise(BlendSegment(clip=layer.clip, segment_index=0)).rotations
    # looped from frame 5 of the 15: output frame 10 plays layer frame 0
    full = mask == 1
    assert np.allclose(quat_angle_between(layered.rotations[10, full], action[0, full]), 0.0, atol=1e-6)
    bad = LayerClip(clip=ClipRef(db_version=motion_db.version, clip_id=motion_db.nclips, start=0, stop=5))
    with pytest.raises(BlendError) as err:
        blender.materialise(BlendSegment(clip=walk, segment_index=0, layer=bad), position=3)
    assert err.value.field == "segments[3].layer.clip.clip_id"
