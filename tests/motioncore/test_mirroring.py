"""Mirroring (motioncore.mirroring) on captured takes of the database's rig, whose right limbs
use other bone axes than the left ones: bones point where their partners' mirrored bones point,
mirroring twice gives the take back, and the left-right pairs are found from the names."""

from __future__ import annotations

import numpy as np
import pytest

from motioncore.mirroring import (
    CONTACTS_MIRRORED,
    mirror_error_m,
    mirror_motion,
    mirror_pairs,
    mirror_positions,
    mirror_reference,
)
from motioncore.rotations import quat_angle_between
from motioncore.skeleton import forward_kinematics

CONTENTS = ("walk", "walk-turn-left", "wave-right-hand", "bow", "kick")


@pytest.fixture(scope="module")
def takes(motion_db):
    db = motion_db
    out = []
    for content in CONTENTS:
        c = next(c for c in db.clips if c.content == content)
        span = slice(c.start, c.start + c.nframes)
        out.append((content, np.asarray(db.rotations[span], float), np.asarray(db.root_positions[span], float)))
    sample = slice(None, None, 97)
    reference = mirror_reference(db.skeleton, np.asarray(db.rotations[sample], float),
                                 np.asarray(db.root_positions[sample], float))
    return db.skeleton, mirror_pairs(db.skeleton.joint_names), reference, out


def test_pairs_from_names():
    names = ["Hips", "Spine", "Foot_L", "Foot_R", "mixamorig:LeftHand", "mixamorig:RightHand"]
    assert mirror_pairs(names).tolist() == [0, 1, 3, 2, 5, 4]
    with pytest.raises(ValueError, match="'Hand_L' has no right partner"):
        mirror_pairs(["Hips", "Hand_L"])


def test_mirrored_bones_point_where_their_partners_mirrored_do(takes):
    skeleton, pairs, reference, clips = takes
    for content, rot, root in clips:
        mrot, mroot = mirror_motion(skeleton, rot, root, pairs, reference)
        assert np.allclose(mroot, mirror_positions(root))
        pos, _ = forward_kinematics(skeleton, rot, root)
        got, _ = forward_kinematics(skeleton, mrot, mroot)
        want = mirror_positions(pos[:, pairs])
        # every bone of a limb chain points the same way as its mirrored partner (exact: the
        # arm, leg and spine bones are aligned in the reference pose)
        for a, b in ((13, 14), (14, 15), (17, 18), (6, 7), (7, 8), (10, 11), (0, 1), (1, 2)):
            d_got = got[:, b] - got[:, a]
            d_want = want[:, b] - want[:, a]
            cos = np.sum(d_got * d_want, -1) / np.linalg.norm(d_got, axis=-1) / np.linalg.norm(d_want, axis=-1)
            assert cos.min() > 0.999, (content, skeleton.joint_names[b])
        # the whole body: within a few centimetres (head, hands and feet keep the reference's
        # small asymmetry)
        err = np.linalg.norm(got - want, axis=-1)
        assert np.median(err) < 0.02 and err.max() < 0.15, content
        assert mirror_error_m(skeleton, rot, root, mrot, mroot, pairs) == pytest.approx(err.max())


def test_mirroring_twice_gives_the_take_back(takes):
    skeleton, pairs, reference, clips = takes
    for _, rot, root in clips:
        once = mirror_motion(skeleton, rot, root, pairs, reference)
        twice_rot, twice_root = mirror_motion(skeleton, *once, pairs, reference)
        assert np.allclose(twice_root, root)
        assert np.degrees(quat_angle_between(twice_rot, rot)).max() < 1e-4


def test_a_symmetric_motion_mirrors_to_itself_up_to_its_side(takes):
    """A bow is nearly symmetric: its mirror's local rotations stay close to the original's,
    so the mirrored joints use the same bone-axis conventions as the captured ones."""
    skeleton, pairs, reference, clips = takes
    _, rot, root = next(c for c in clips if c[0] == "bow")
    mrot, _ = mirror_motion(skeleton, rot, root, pairs, reference)
    angle = np.degrees(quat_angle_between(mrot[:, 1:], rot[:, 1:]))
    assert np.median(angle) < 15


def test_contact_channels_swap_sides():
    contacts = np.array([[1, 0, 0, 0], [0, 0, 1, 1]])
    assert contacts[:, CONTACTS_MIRRORED].tolist() == [[0, 0, 1, 0], [1, 1, 0, 0]]
