"""The import overrides a user writes: `joints.yaml` beside the BVH files, or `--joint-map FILE`.

Every key is optional; what is left out is detected (motioncore.import_conventions):

    up_axis: z            # y | z
    unit: inch            # mm | cm | m | inch, or metres per file unit (0.01)
    root_offset: add      # replace | add: the root's position channels replace / add to its OFFSET
    bind_pose_frames: 1   # leading frames to drop from every file (0 keeps all)
    roles:                # role -> joint name (roles: motioncore.joint_roles.ROLES)
      left_ankle: CC_Base_L_Foot
"""

from __future__ import annotations

from pathlib import Path

import yaml

from motioncore.import_conventions import ROOT_OFFSET_RULES, UNITS, UP_AXES
from motioncore.joint_roles import ROLES, few

JOINT_MAP_FILE = "joints.yaml"
KEYS = ("up_axis", "unit", "root_offset", "bind_pose_frames", "roles")


class JointMapError(ValueError):
    """A joint map that cannot be read; the message names the file and the key."""


def load_joint_map(path: Path) -> dict:
    """The overrides in a joint map file, checked (JointMapError naming the key)."""
    try:
        data = yaml.safe_load(Path(path).read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise JointMapError(f"{path}: cannot read: {str(exc).splitlines()[0]}") from exc
    if not isinstance(data, dict):
        raise JointMapError(f"{path}: expected a mapping of {', '.join(KEYS)}")
    unknown = sorted(set(data) - set(KEYS))
    if unknown:
        raise JointMapError(f"{path}: unknown keys {few(unknown)}; the keys are {', '.join(KEYS)}")
    out: dict = {}
    if "up_axis" in data:
        up = str(data["up_axis"]).lower()
        if up not in UP_AXES:
            raise JointMapError(f"{path}: up_axis is {data['up_axis']!r}; use {' or '.join(UP_AXES)}")
        out["up_axis"] = up
    if "unit" in data:
        unit = data["unit"]
        if isinstance(unit, str) and unit.lower() in UNITS:
            out["unit"] = unit.lower()
        elif isinstance(unit, (int, float)) and not isinstance(unit, bool) and unit > 0:
            out["unit"] = float(unit)
        else:
            raise JointMapError(f"{path}: unit is {unit!r}; use {', '.join(UNITS)} or metres per file unit")
    if "root_offset" in data:
        if data["root_offset"] not in ROOT_OFFSET_RULES:
            raise JointMapError(f"{path}: root_offset is {data['root_offset']!r}; use replace or add")
        out["root_offset"] = data["root_offset"]
    if "bind_pose_frames" in data:
        frames = data["bind_pose_frames"]
        if not isinstance(frames, int) or isinstance(frames, bool) or frames < 0:
            raise JointMapError(f"{path}: bind_pose_frames is {frames!r}; use a whole number >= 0")
        out["bind_pose_frames"] = frames
    if "roles" in data:
        roles = data["roles"] or {}
        if not isinstance(roles, dict) or not all(isinstance(v, str) for v in roles.values()):
            raise JointMapError(f"{path}: roles must map a role to a joint name")
        bad = sorted(set(roles) - set(ROLES))
        if bad:
            raise JointMapError(f"{path}: unknown roles {few(bad)}; roles are {', '.join(ROLES)}")
        out["roles"] = {str(k): str(v) for k, v in roles.items()}
    return out
