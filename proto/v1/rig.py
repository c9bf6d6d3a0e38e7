"""The rig a generation is retargeted to (GenerateRequest.rig): one the server holds, or inline.

A rig is a skeleton with its rest pose: a BVH file (its hierarchy; the rest pose is the
zero-rotation pose, or the first frame when that one does not stand) or a GLB (the first
skin's joints, the nodes' rest transforms). Joint roles (hips, thighs, hands, ...) are read
from the joint names; `joint_map` names any the names do not say. Output frames, skeleton and
files are then the rig's: its joint names and order, its bone lengths (metres), its rest
frames (the rotations are local to its joints' rest axes). The hips keep the plan's ground
path (the same places, the same arrival), at the rig's own height (its leg length over the
database skeleton's times the database's); planted feet keep their footprints.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, model_validator

RIG_NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9._\-]*$"


class RigSpec(BaseModel):
    """Exactly one of `name`, `bvh` and `glb_base64`, and an optional joint map."""

    model_config = ConfigDict(extra="forbid")

    name: str | None = Field(
        default=None, min_length=1, max_length=64, pattern=RIG_NAME_PATTERN,
        description="Name of a rig the server holds (GET /v1/rigs).",
    )
    bvh: str | None = Field(
        default=None, min_length=1,
        description="The rig as BVH text (hierarchy, and at least one frame); units are read from the leg length.",
    )
    glb_base64: str | None = Field(
        default=None, min_length=1, description="The rig as a GLB (glTF 2.0 binary), base64-encoded; metres.",
    )
    joint_map: dict[str, str] | None = Field(
        default=None,
        description="Role -> joint name of the rig, for roles its names do not say (roles: hips, head, "
        "left_shoulder (the upper arm), left_hand, left_thigh, left_knee, left_ankle, left_toe, and right_...).",
    )

    @model_validator(mode="after")
    def _one_source(self) -> RigSpec:
        given = [k for k in ("name", "bvh", "glb_base64") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("give exactly one of `name`, `bvh` and `glb_base64`")
        return self


class RigInfo(BaseModel):
    """A rig the server holds (GET /v1/rigs)."""

    name: str = Field(description="Name to give as `rig.name`.")
    format: str = Field(description="File format: 'bvh' or 'glb'.")
    joints: int = Field(ge=1, description="Number of joints.")
    leg_scale: float = Field(gt=0, description="Its leg length over the database skeleton's (the hips' height scale).")
    note: str = Field(description="How it was read (unit, rest pose).")


__all__ = ["RIG_NAME_PATTERN", "RigInfo", "RigSpec"]
