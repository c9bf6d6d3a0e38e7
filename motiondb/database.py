"""Opening the motion database artifact (memory-mapped, read-only).

Layout of a database folder (all arrays float32, frames of all clips concatenated at 30 fps):
    meta.json            format, version (content hash), fps, skeleton, clip table, skipped
                         files, licences and attribution (per dataset), how the files were
                         read ("import": up axis, unit, root OFFSET rule, bind-pose frames,
                         roles, hip and floor height, with reasons), measured gait speeds
                         (motiondb.gait_speeds; recomputed on open when absent or stale)
    rotations.npy        (N, J, 4) local joint rotations, quaternions (w, x, y, z)
    root_positions.npy   (N, 3)    root (hip) world position, metres
    positions.npy        (N, J, 3) world joint positions, metres
    contacts.npy         (N, 4)    foot contacts (left ankle, left toe, right ankle, right toe), 0/1
Services keep their own derived artifacts (indexes, checkpoints) in sub-folders named after
the service, tagged with the database version they were built from.
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from motioncore.bodyparts import BodyParts, find_body_parts
from motioncore.skeleton import Motion, Skeleton
from motiondb.gait_speeds import METHOD as GAIT_SPEEDS_METHOD
from motiondb.gait_speeds import SPEEDS_V1, gait_speed_table, with_step_lengths

FORMAT = 1
ARRAYS = ("rotations", "root_positions", "positions", "contacts")
ATTRIBUTION = (
    "Motion data: Bandai-Namco-Research-Motiondataset (Kobayashi et al., 'Motion Capture Dataset "
    "for Practical Use of AI-based Motion Editing and Stylization', arXiv:2306.08861), licensed "
    "CC BY-NC 4.0: non-commercial use only, attribution required."
)


class DatabaseError(RuntimeError):
    """The database is missing, incomplete or of another format."""


@dataclass(frozen=True)
class ClipInfo:
    id: int  # index in the clip table
    name: str  # source file, relative to the source root
    dataset: str  # e.g. "bandai-1"
    content: str | None  # content label, e.g. "walk"
    style: str | None  # style label, e.g. "happy"
    captions: tuple[str, ...]  # plain-English captions, most specific first
    start: int  # first frame in the concatenated arrays
    nframes: int  # number of frames (30 fps)

    @property
    def stop(self) -> int:
        return self.start + self.nframes

    def to_dict(self) -> dict:
        return {
            "id": self.id,
            "name": self.name,
            "dataset": self.dataset,
            "content": self.content,
            "style": self.style,
            "captions": list(self.captions),
            "start": self.start,
            "nframes": self.nframes,
        }


class MotionDatabase:
    """A read-only view of a built database. Arrays are memory-mapped."""

    def __init__(self, path: Path, meta: dict, arrays: dict[str, np.ndarray]) -> None:
        self.path = Path(path)
        self.meta = meta
        self.version: str = meta["version"]
        self.fps: float = float(meta["fps"])
        self.skeleton = Skeleton.from_dict(meta["skeleton"])
        self.body_parts: BodyParts = find_body_parts(self.skeleton, (meta.get("import") or {}).get("joint_map"))
        self.clips = [
            ClipInfo(
                c["id"],
                c["name"],
                c["dataset"],
                c.get("content"),
                c.get("style"),
                tuple(c["captions"]),
                c["start"],
                c["nframes"],
            )
            for c in meta["clips"]
        ]
        self.rotations: np.ndarray = arrays["rotations"]
        self.root_positions: np.ndarray = arrays["root_positions"]
        self.positions: np.ndarray = arrays["positions"]
        self.contacts: np.ndarray = arrays["contacts"]
        # frame -> clip id, for mapping feature-index hits back to clips
        self.frame_clip = np.repeat(np.arange(len(self.clips), dtype=np.int32), [c.nframes for c in self.clips])

    @property
    def nframes(self) -> int:
        return int(self.rotations.shape[0])

    @property
    def nclips(self) -> int:
        return len(self.clips)

    @functools.cached_property
    def gait_speeds(self) -> dict:
        """Hip ground speed per locomotion content and style (motiondb.gait_speeds table).

        Stored by the build; a database built before the table existed, or with another
        measurement method, is measured here on first use (milliseconds, nothing is written).
        """
        stored = self.meta.get("gait_speeds")
        if isinstance(stored, dict) and stored.get("method") == GAIT_SPEEDS_METHOD:
            return stored
        if isinstance(stored, dict) and stored.get("method") == SPEEDS_V1:  # only the step lengths are new
            return with_step_lengths(stored, self.clips, self.root_positions, self.fps, self.contacts)
        return gait_speed_table(self.clips, self.root_positions, self.fps, self.contacts)

    def clip(self, clip_id: int) -> ClipInfo:
        if not 0 <= clip_id < len(self.clips):
            raise KeyError(f"unknown clip id {clip_id}; the database holds clips 0..{len(self.clips) - 1}")
        return self.clips[clip_id]

    def clip_motion(self, clip_id: int, start: int = 0, stop: int | None = None) -> Motion:
        """Frames [start, stop) of a clip, relative to the clip, as a Motion (copies, float64)."""
        info = self.clip(clip_id)
        stop = info.nframes if stop is None else stop
        if not 0 <= start < stop <= info.nframes:
            raise IndexError(f"frame range [{start}, {stop}) outside clip {clip_id} of {info.nframes} frames")
        sl = slice(info.start + start, info.start + stop)
        return Motion(
            self.skeleton,
            np.asarray(self.rotations[sl], dtype=np.float64),
            np.asarray(self.root_positions[sl], dtype=np.float64),
            fps=self.fps,
        )

    def summary(self) -> dict:
        return {
            "path": str(self.path),
            "version": self.version,
            "clips": self.nclips,
            "frames": self.nframes,
            "fps": self.fps,
            "joints": self.skeleton.njoints,
            "joint_names": list(self.skeleton.joint_names),
            "duration_s": round(self.nframes / self.fps, 2),
            "datasets": sorted({c.dataset for c in self.clips}),
            "skipped": self.meta.get("skipped", []),
            "licences": self.meta.get("licences", {}),
            "attribution": self.meta.get("attribution", ATTRIBUTION),
            "attributions": self.meta.get("attributions", {d: ATTRIBUTION for d in self.meta.get("licences", {})}),
            # how the files were read (import_conventions); None for a database built before it was recorded
            "import": self.meta.get("import"),
            "gait_speeds": self.gait_speeds,
        }


def open_database(path: Path) -> MotionDatabase:
    path = Path(path)
    meta_file = path / "meta.json"
    if not meta_file.exists():
        raise DatabaseError(f"no motion database at {path} (run `storymotion db build`)")
    meta = json.loads(meta_file.read_text())
    if meta.get("format") != FORMAT:
        raise DatabaseError(f"database at {path} has format {meta.get('format')}, this code reads format {FORMAT}")
    arrays = {}
    for name in ARRAYS:
        file = path / f"{name}.npy"
        if not file.exists():
            raise DatabaseError(f"database at {path} lacks {file.name} (incomplete build?)")
        arrays[name] = np.load(file, mmap_mode="r")
    return MotionDatabase(path, meta, arrays)


def clip_ref_motion(
    db: MotionDatabase,
    clip_id: int,
    start: int,
    stop: int,
    rotation_deg: float | np.ndarray,
    translation_xz,  # noqa: ANN001
    frame_transforms=None,  # noqa: ANN001
    hold_frames: int | None = None,
    rate: float | None = None,
) -> Motion:
    """The frames a clip reference names, placed on the ground by its 2D alignment: one
    (rotation_deg, translation) for all frames, or per frame `frame_transforms` (T, 3) rows of
    [rotation_deg, x, z] (proto.v1.ClipRef.frame_transforms). With a playback `rate`, one output
    frame per frame_transforms row, at clip frames start + k * rate (motioncore.playback_rate)."""
    from motioncore.character import apply_ground_transform

    if rate is not None:
        from motioncore.playback_rate import retime_motion

        if frame_transforms is None:
            raise ValueError("a clip played at a rate needs frame_transforms (one row per output frame)")
        played = db.clip_motion(clip_id, start, min(stop + 1, db.clip(clip_id).nframes))
        rotations, root = retime_motion(
            played.rotations, played.root_positions, rate, len(np.asarray(frame_transforms).reshape(-1, 3))
        )
        motion = Motion(db.skeleton, rotations, root, fps=db.fps)
    else:
        motion = db.clip_motion(clip_id, start, stop)
    if hold_frames is not None:  # a held pose: frame `start` repeated (proto.v1.ClipRef.hold_frames)
        motion = Motion(db.skeleton, np.repeat(motion.rotations[:1], hold_frames, axis=0),
                        np.repeat(motion.root_positions[:1], hold_frames, axis=0), fps=db.fps)
    if frame_transforms is not None:
        per_frame = np.asarray(frame_transforms, dtype=float).reshape(-1, 3)
        if len(per_frame) != motion.nframes:
            raise ValueError(f"frame_transforms has {len(per_frame)} rows for {motion.nframes} frames")
        rotation_deg, translation_xz = per_frame[:, 0], per_frame[:, 1:]
    root_pos, root_rot = apply_ground_transform(
        motion.root_positions, motion.rotations[:, 0], rotation_deg, translation_xz
    )
    rotations = motion.rotations.copy()
    rotations[:, 0] = root_rot
    return Motion(db.skeleton, rotations, root_pos, fps=db.fps)
