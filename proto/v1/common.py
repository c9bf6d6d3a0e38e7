"""Messages shared by every service: skeleton, clip reference, error envelope."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, model_validator

from motioncore import CANONICAL_FPS


class SkeletonMessage(BaseModel):
    """A joint hierarchy. Joint 0 is the root (the hips); parents precede children."""

    model_config = ConfigDict(extra="forbid")

    joint_names: list[str] = Field(description="Joint names, root first; length J.")
    parents: list[int] = Field(description="Parent index per joint; -1 for the root; length J.")
    offsets_m: list[list[float]] = Field(
        description="Rest offset of each joint from its parent, metres, in the parent's frame; (J, 3)."
    )
    end_sites_m: dict[int, list[float]] = Field(
        default_factory=dict,
        description="End-site offsets (metres, child frame) keyed by the joint index that carries them.",
    )
    fps: float = Field(CANONICAL_FPS, description="Frame rate of motion on this skeleton, frames per second.")


class ClipRef(BaseModel):
    """A reference to frames of one clip in the motion database (no poses are copied)."""

    model_config = ConfigDict(extra="forbid")

    db_version: str = Field(description="Content hash of the motion database the ids refer to.")
    clip_id: int = Field(ge=0, description="Index into the database's clip table.")
    start: int = Field(ge=0, description="First frame, relative to the clip's first frame (30 fps).")
    stop: int = Field(gt=0, description="One past the last frame, relative to the clip (30 fps).")
    rotation_deg: float = Field(
        0.0, description="Ground rotation applied about +Y before translating, degrees (0 = none)."
    )
    translation_m: tuple[float, float] = Field(
        (0.0, 0.0), description="Ground translation (x, z) applied after rotation, metres."
    )
    frame_transforms: list[tuple[float, float, float]] | None = Field(
        default=None,
        description="Per-frame ground transforms [rotation_deg about +Y, x, z metres], one per frame of "
        "[start, stop), replacing rotation_deg / translation_m frame by frame: the path follower's "
        "bounded root corrections. Null: every frame uses rotation_deg / translation_m.",
    )
    hold_frames: int | None = Field(
        default=None,
        ge=1,
        description="A held pose: frame `start` (with stop = start + 1) plays this many times, e.g. a "
        "standing segment's standing pose; frame_transforms then has one row per held frame (a turn on "
        "the spot). Null: the frames [start, stop) play once each.",
    )
    rate: float | None = Field(
        default=None,
        gt=0,
        exclude_if=lambda v: v is None,  # a clip at its own speed serialises as before the rate existed
        description="Playback rate (a retimed locomotion pick, motioncore.playback_rate): output frame k shows the "
        "clip at frame start + k * rate, interpolated between frames; the pick plays one output frame per "
        "frame_transforms row (required with a rate), and stop is the frame it would play next (playing on "
        "continues there; frame stop is read when the clip has it). Omitted: one clip frame per output frame.",
    )

    @model_validator(mode="after")
    def _rate_needs_transforms(self) -> ClipRef:
        if self.rate is None:
            return self
        if self.frame_transforms is None or self.hold_frames is not None:
            raise ValueError("clip.rate needs frame_transforms (one row per output frame) and no hold_frames")
        if self.start + (len(self.frame_transforms) - 1) * self.rate > self.stop + 1e-6:
            raise ValueError(f"clip.rate {self.rate} plays {len(self.frame_transforms)} frames past stop {self.stop}")
        return self

    @property
    def nframes(self) -> int:
        """Output frames this reference plays."""
        if self.rate is not None and self.frame_transforms is not None:
            return len(self.frame_transforms)
        return self.hold_frames if self.hold_frames is not None else self.stop - self.start


class LayerClip(BaseModel):
    """The upper-body layer of a pick in a layered segment (proto.v1.plan.SegmentLayer, "waves
    while walking"): an action clip whose spine-and-above local rotations replace the pick's
    (services/blender/domain/layered.py). Looped: output frame k of the pick plays layer frame
    start + (offset + k) mod (stop - start); its ground transform is unused (only local
    rotations are taken; the root, hips and legs stay the pick's)."""

    model_config = ConfigDict(extra="forbid")

    clip: ClipRef = Field(description="Frames [start, stop) of the action clip that is looped.")
    offset: int = Field(default=0, ge=0, description="Layer frames already played in this segment before "
                        "the pick's first frame, so the loop runs on across picks.")
    caption: str = Field(default="", description="The database caption the layer's text matched.")
    similarity: float = Field(default=0.0, description="Cosine similarity of the layer's text and caption.")


class ErrorBody(BaseModel):
    type: str = Field(description="Machine-readable error kind, e.g. 'validation_error', 'not_found'.")
    message: str = Field(description="A sentence a person can act on.")
    field: str | None = Field(
        None,
        description="Path of the offending input field: names joined by dots, list indices in brackets "
        "(`scene.locations[2].position`, `batch[3].story`); null when no single field is at fault.",
    )


class ErrorEnvelope(BaseModel):
    """The one error shape of every 4xx/5xx response of every service."""

    error: ErrorBody = Field(description="What went wrong, and which input field caused it.")
