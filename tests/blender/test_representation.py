"""Frame representation: layout, 6D round trips, canonical frame."""

from __future__ import annotations

import numpy as np
import pytest

from motioncore.rotations import quat_normalize, quat_rotate, quat_to_matrix
from services.blender.domain.representation import (
    canonical_transform,
    decode_frames,
    encode_frames,
    from_canonical,
    layout_for,
    root_yaw_deg,
    to_canonical,
)


def _random(seed: int, nframes: int = 12, njoints: int = 21):
    rng = np.random.default_rng(seed)
    rot = quat_normalize(rng.normal(size=(nframes, njoints, 4)))
    root = rng.normal(size=(nframes, 3))
    return rot, root


def test_layout_size_is_j6_plus_8():
    layout = layout_for(21)
    assert layout.size == 21 * 6 + 8 == 134
    assert (layout.root.start, layout.contacts.start, layout.mask) == (126, 129, 133)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_encode_decode_round_trip(seed):
    rot, root = _random(seed)
    contacts = (np.random.default_rng(seed).random((12, 4)) > 0.5).astype(float)
    masked = np.arange(12) % 3 == 0
    x = encode_frames(rot, root, contacts, masked)
    assert x.shape == (12, 134) and x.dtype == np.float32
    assert np.array_equal(x[:, -1], masked.astype(np.float32))
    rot2, root2, contacts2 = decode_frames(x, 21)
    np.testing.assert_allclose(quat_to_matrix(rot2), quat_to_matrix(rot), atol=1e-5)  # q and -q alike
    np.testing.assert_allclose(root2, root, atol=1e-6)
    np.testing.assert_array_equal(contacts2, contacts)


def test_decode_rejects_wrong_width():
    with pytest.raises(ValueError, match="134"):
        decode_frames(np.zeros((3, 100)), 21)


@pytest.mark.parametrize("seed", [0, 3])
def test_canonical_round_trip_and_anchor(seed):
    rot, root = _random(seed)
    yaw, origin = canonical_transform(rot[-1, 0], root[-1])
    rot_c, root_c = to_canonical(rot, root, yaw, origin)
    # the anchor frame's root stands at the ground origin (height kept), facing +Z
    np.testing.assert_allclose(root_c[-1, [0, 2]], 0.0, atol=1e-9)
    assert root_c[-1, 1] == pytest.approx(root[-1, 1])
    assert root_yaw_deg(rot_c[-1, 0]) == pytest.approx(0.0, abs=1e-6)
    # only the root joint's rotation changes
    np.testing.assert_allclose(rot_c[:, 1:], rot[:, 1:])
    rot_w, root_w = from_canonical(rot_c, root_c, yaw, origin)
    np.testing.assert_allclose(quat_to_matrix(rot_w), quat_to_matrix(rot), atol=1e-9)
    np.testing.assert_allclose(root_w, root, atol=1e-9)


def test_canonical_is_rigid():
    rot, root = _random(5)
    yaw, origin = canonical_transform(rot[-1, 0], root[-1])
    _, root_c = to_canonical(rot, root, yaw, origin)
    d = np.linalg.norm(root[:, None] - root[None], axis=-1)
    d_c = np.linalg.norm(root_c[:, None] - root_c[None], axis=-1)
    np.testing.assert_allclose(d, d_c, atol=1e-9)
    # yaw convention: a root facing +X has yaw 90 (motioncore: 0 = +Z, 90 = +X)
    q = np.array([np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0])
    assert quat_rotate(q, np.array([0.0, 0.0, 1.0]))[0] == pytest.approx(1.0)
    assert root_yaw_deg(q) == pytest.approx(90.0)
