"""Clip placement: the frames a clip reference names, checked against the database and placed
on the ground where the plan puts them; and whether a placed clip plays on from the one before.

A BlendSegment's clip reference names frames [start, stop) of a database clip, a rigid
placement (rotation_deg about +Y, translation_m on the ground) or one per frame
(frame_transforms, the path follower's), a held pose (hold_frames), and optionally a layer: an
upper-body clip looped over it (layered module). Bad references are BlendErrors naming the
field (segments[i].clip...).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from motioncore.character import rotate_ground, wrap_angle_deg
from motiondb.database import MotionDatabase, clip_ref_motion
from proto.v1.blend import BlendSegment
from proto.v1.common import LayerClip
from services.blender.domain.frame_checks import check_angles, check_positions
from services.blender.domain.layered import layered_rotations, loop_indices, upper_body_mask
from services.blender.domain.transitions import BlendError, OtherDatabase, UnknownClip

# A junction whose placement jumps by at most this is a continuation (no transition): the
# path follower's per-frame correction is bounded far below (a few mm and degrees a frame).
CONTINUATION_MAX_M = 0.05
CONTINUATION_MAX_DEG = 5.0


@dataclass(frozen=True)
class PlacedClip:
    """A clip reference's frames on the ground."""

    rotations: np.ndarray  # (T, J, 4) local
    root: np.ndarray  # (T, 3) metres
    source: tuple[int, int, int]  # (clip_id, start, stop) in the database
    placement: tuple[np.ndarray, np.ndarray]  # first/last frame's [rotation_deg, x, z]


class Placed(Protocol):
    """What a continuation is judged on: a clip's database frames, placement and root."""

    @property
    def source(self) -> tuple[int, int, int] | None: ...

    @property
    def placement(self) -> tuple[np.ndarray, np.ndarray] | None: ...

    @property
    def root(self) -> np.ndarray: ...


class ClipPlacement:
    """Places the clip references of one database on the ground (and checks them against it)."""

    def __init__(self, db: MotionDatabase) -> None:
        self.db = db
        self._upper_mask: np.ndarray | None = None  # (J,) layer weights, found when a layer first arrives

    def place(self, segment: BlendSegment, position: int = 0) -> PlacedClip:
        """The frames a BlendSegment names, on the ground; BlendError naming the field."""
        ref = segment.clip
        field = f"segments[{position}].clip"
        if ref.db_version and ref.db_version != self.db.version:
            raise OtherDatabase(
                f"clip reference is for database {ref.db_version!r}, this service reads {self.db.version!r}",
                field=f"{field}.db_version",
            )
        if not 0 <= ref.clip_id < self.db.nclips:
            raise UnknownClip(
                f"unknown clip id {ref.clip_id}; the database holds clips 0..{self.db.nclips - 1}",
                field=f"{field}.clip_id",
            )
        info = self.db.clip(ref.clip_id)
        if not 0 <= ref.start < ref.stop <= info.nframes:
            raise BlendError(
                f"frame range [{ref.start}, {ref.stop}) is outside clip {ref.clip_id} of {info.nframes} frames",
                field=f"{field}.stop",
            )
        transforms = None
        if ref.frame_transforms is not None:
            transforms = np.asarray(ref.frame_transforms, dtype=np.float64).reshape(-1, 3)
            if len(transforms) != ref.nframes:
                raise BlendError(
                    f"frame_transforms has {len(transforms)} rows for the {ref.nframes} frames "
                    f"[{ref.start}, {ref.stop})",
                    field=f"{field}.frame_transforms",
                )
            if not np.all(np.isfinite(transforms)):
                raise BlendError("frame_transforms contains NaN or infinite values", field=f"{field}.frame_transforms")
            check_angles(transforms[:, 0], f"{field}.frame_transforms")
            check_positions(transforms[:, 1:], f"{field}.frame_transforms")
        if ref.rate is not None and ref.start + (ref.nframes - 1) * ref.rate > min(ref.stop, info.nframes - 1) + 1e-6:
            raise BlendError(
                f"at rate {ref.rate:g} the {ref.nframes} frames from {ref.start} run past the clip's "
                f"{info.nframes} frames", field=f"{field}.rate",
            )
        if ref.hold_frames is not None and ref.stop != ref.start + 1:
            raise BlendError(
                f"a held pose names one frame (stop = start + 1), got [{ref.start}, {ref.stop})", field=f"{field}.stop"
            )
        check_angles(np.array(ref.rotation_deg), f"{field}.rotation_deg")
        check_positions(np.array(ref.translation_m), f"{field}.translation_m")
        motion = clip_ref_motion(
            self.db, ref.clip_id, ref.start, ref.stop, ref.rotation_deg, ref.translation_m, transforms,
            hold_frames=ref.hold_frames, rate=ref.rate,
        )
        if transforms is None:
            rigid = np.array([ref.rotation_deg, *ref.translation_m], dtype=np.float64)
            placement = (rigid, rigid)
        else:
            placement = (transforms[0], transforms[-1])
        rotations = motion.rotations
        if segment.layer is not None:
            rotations = self._layered(rotations, segment.layer, f"segments[{position}].layer")
        return PlacedClip(rotations, motion.root_positions, (ref.clip_id, ref.start, ref.stop), placement)

    def _layered(self, rotations: np.ndarray, layer: LayerClip, field: str) -> np.ndarray:
        """rotations (T, J, 4) with the spine and above from the looped layer clip (layered module)."""
        ref = layer.clip
        if ref.db_version and ref.db_version != self.db.version:
            raise OtherDatabase(f"layer clip is for database {ref.db_version!r}, this service reads "
                                f"{self.db.version!r}", field=f"{field}.clip.db_version")
        if not 0 <= ref.clip_id < self.db.nclips:
            raise UnknownClip(f"unknown layer clip id {ref.clip_id}; the database holds clips "
                              f"0..{self.db.nclips - 1}", field=f"{field}.clip.clip_id")
        if not 0 <= ref.start < ref.stop <= self.db.clip(ref.clip_id).nframes:
            raise BlendError(f"layer frame range [{ref.start}, {ref.stop}) is outside clip {ref.clip_id}",
                             field=f"{field}.clip.stop")
        if self._upper_mask is None:
            try:
                self._upper_mask = upper_body_mask(self.db.skeleton)
            except ValueError as exc:  # RetargetError: no spine and arms to layer on this skeleton
                raise BlendError(f"cannot layer an upper body on this skeleton: {exc}", field=field) from exc
        action = clip_ref_motion(self.db, ref.clip_id, ref.start, ref.stop, 0.0, (0.0, 0.0), None).rotations
        frames = loop_indices(len(rotations), len(action), layer.offset)
        return layered_rotations(rotations, action[frames], self._upper_mask)

    def continues(self, prev: Placed, clip: Placed) -> bool:
        """True when `clip` plays on from `prev`: the same database clip, the next frames, and
        placed where prev's placement puts them (up to the path follower's per-frame
        correction). Such a junction is captured motion and gets no transition."""
        if prev.source is None or clip.source is None or prev.placement is None or clip.placement is None:
            return False
        if prev.source[0] != clip.source[0] or prev.source[2] != clip.source[1]:
            return False
        last, first = prev.placement[1], clip.placement[0]
        if abs(float(wrap_angle_deg(first[0] - last[0]))) > CONTINUATION_MAX_DEG:
            return False
        raw = self.db.clip_motion(clip.source[0], clip.source[1], clip.source[1] + 1).root_positions[0, [0, 2]]
        predicted = rotate_ground(raw, float(last[0])) + last[1:]
        return float(np.linalg.norm(predicted - clip.root[0, [0, 2]])) <= CONTINUATION_MAX_M
