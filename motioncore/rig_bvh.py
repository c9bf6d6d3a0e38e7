"""A rig read from a BVH file: its unit (from the leg length when not given) and its rest pose
(the zero rotations when they stand, else the first frame). motioncore.glb.rig_from_glb reads
a GLB rig."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from motioncore.body import Body, find_body
from motioncore.bvh import BvhFile, bvh_to_motion
from motioncore.canonical_pose import facing_yaw_deg, feet_on_floor_root
from motioncore.rig import RetargetError, Rig
from motioncore.rotations import quat_identity, quat_normalize
from motioncore.skeleton import Skeleton, forward_kinematics

# Metres per file unit a BVH rig may be written in; the one that gives a leg (thigh + shin)
# nearest REFERENCE_LEG_M on a log scale is taken (the units are >= 2.5x apart).
RIG_UNITS: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001, "inch": 0.0254}
REFERENCE_LEG_M = 0.85


def _upright(skeleton: Skeleton, body: Body, rotations: np.ndarray) -> bool:
    """Whether a pose stands: its hips well above its ankles, its chest above its hips, its
    left-right axis level."""
    positions, _ = forward_kinematics(skeleton, rotations, np.zeros(3))
    try:
        facing_yaw_deg(body, positions)
    except RetargetError:
        return False
    ankles = np.mean([positions[leg.end, 1] for leg in body.legs])
    chest = body.spine[-1] if body.spine else body.arms[0].upper
    return bool(positions[body.hips, 1] - ankles > 0.6 * body.leg_length(positions)
                and positions[chest, 1] > positions[body.hips, 1])


def rig_from_bvh(bvh: BvhFile, *, unit: str | float | None = None, joint_map: Mapping[str, str] | None = None,
                 floor_m: float = 0.03) -> tuple[Rig, str]:
    """The rig of a BVH file (motioncore.bvh.BvhFile) and a sentence saying how it was read.

    The rest pose is the file's zero-rotation pose (the BVH convention) when it stands upright,
    else its first frame (mocap files whose zero pose is not a pose, such as Bandai's). unit:
    a RIG_UNITS name or metres per file unit; None decides from the leg length. The rest pose
    stands with its lowest foot joint at floor_m over the origin. Every joint is kept (a static
    root above the hips too)."""
    raw = bvh_to_motion(bvh, unit_scale=1.0, collapse_static_root=False)
    body = find_body(raw.skeleton, joint_map)
    if unit is None:
        offsets = raw.skeleton.offsets
        length = float(np.mean([np.linalg.norm(offsets[leg.lower]) + np.linalg.norm(offsets[leg.end])
                                for leg in body.legs]))
        if length <= 0:
            raise RetargetError("the rig's legs have no length")
        name = min(RIG_UNITS, key=lambda u: abs(np.log(length * RIG_UNITS[u] / REFERENCE_LEG_M)))
        scale, said = RIG_UNITS[name], f"unit {name} (legs {length * RIG_UNITS[name]:.2f} m)"
    else:
        scale = RIG_UNITS[unit] if isinstance(unit, str) else float(unit)
        said = f"unit {unit} (given)"
    sk = Skeleton(raw.skeleton.joint_names, raw.skeleton.parents, raw.skeleton.offsets * scale,
                  {k: v * scale for k, v in raw.skeleton.end_sites.items()})
    zero = quat_identity((sk.njoints,))
    if _upright(sk, body, zero):
        rest, said = zero, said + "; rest pose: the zero rotations"
    elif _upright(sk, body, raw.rotations[0]):
        rest, said = quat_normalize(raw.rotations[0]), said + "; rest pose: frame 1 (the zero rotations do not stand)"
    else:
        raise RetargetError("neither the rig's zero-rotation pose nor its first frame stands upright")
    return Rig(sk, rest, feet_on_floor_root(sk, body, rest, floor_m)), said
