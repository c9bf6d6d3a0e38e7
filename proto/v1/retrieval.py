"""Retrieval wire messages: clip picks matched to a plan, one by one.

Conventions (motioncore): metres, Y up; the ground is (x, z); a facing angle is degrees about
+Y, 0 = +Z, 90 = +X; frames are at 30 fps. A pick names frames of a database clip by
reference (proto.v1.ClipRef) together with the 2D ground alignment that places them where the
animation needs them (motiondb.database.clip_ref_motion applies it).

Stable contract (v1): fields may be added with defaults, never renamed or removed.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from proto.v1.common import ClipRef, LayerClip
from proto.v1.plan import Plan


class StartPose(BaseModel):
    """The database pose the character is in at t = 0 (placed at the plan's start position)."""

    model_config = ConfigDict(extra="forbid")

    clip_id: int = Field(ge=0, description="Database clip the start pose comes from.")
    frame: int = Field(ge=0, description="Frame within that clip (relative to the clip, 30 fps).")


class Pick(BaseModel):
    """One matched clip piece. Picks tile the plan: each starts where the previous one ended."""

    model_config = ConfigDict(extra="forbid")

    segment_index: int = Field(ge=0, description="Index of the plan segment this pick belongs to.")
    clip: ClipRef = Field(
        description="Frames [start, stop) of a clip (30 fps) and the ground rotation (degrees "
        "about +Y) and translation (x, z metres) that align them to the character."
    )
    output_start_frame: int = Field(
        ge=0, description="Frame of the output animation (30 fps) where this pick's first frame plays."
    )
    caption: str = Field(description="The database caption the segment's text matched for this clip.")
    similarity: float = Field(description="Cosine similarity between segment text and caption, [-1, 1].")
    feature_cost: float = Field(
        ge=0,
        description="Weighted squared feature distance of the chosen frame to the query "
        "(z-scored features, profile weights); lower is better, unitless.",
    )
    warnings: list[str] = Field(default_factory=list, description="Things a person should know.")
    layer: LayerClip | None = Field(
        default=None, description="The segment's upper-body layer clip (a layered segment, plan.SegmentLayer); "
        "null = the whole body plays `clip`.")
    hold: str | None = Field(
        default=None,
        description="A standing segment played as a held standing pose from the database (clip.hold_frames): "
        "what was held and why; null for a clip played as captured.",
    )

    @property
    def nframes(self) -> int:
        return self.clip.nframes


class BusyClip(BaseModel):
    """A database clip another character of the story plays over output frames [start_frame,
    stop_frame) (30 fps): retrieval picks other clips for those frames (proto.v1.cast)."""

    model_config = ConfigDict(extra="forbid")

    clip_id: int = Field(ge=0, description="Database clip the other character plays.")
    start_frame: int = Field(ge=0, description="First output frame (30 fps) it plays.")
    stop_frame: int = Field(ge=0, description="One past the last output frame (30 fps) it plays.")
    # a character matched again from a segment on keeps, before that segment, the exclusions its
    # previous run had: a whole walk then makes the same picks as one resumed at that segment
    # (left out of the JSON at their defaults: a whole-plan exclusion's body stays as small as it was)
    start_segment: int = Field(default=0, ge=0, exclude_if=lambda v: v == 0,
                               description="First plan segment whose picks avoid it.")
    stop_segment: int | None = Field(
        default=None, ge=0, exclude_if=lambda v: v is None,
        description="One past the last plan segment whose picks avoid it (None: the plan's end).")


# Busy clips one match request may name (a cast of six with a pick a second for an hour is ~20k).
MAX_BUSY_CLIPS = 100_000


class MatchRequest(BaseModel):
    """Body of POST /v1/match."""

    model_config = ConfigDict(extra="forbid")

    plan: Plan = Field(description="The plan to match (proto.v1.plan.Plan).")
    seed: int = Field(default=0, ge=0, description="Seed of the random choice among the best picks.")
    start: StartPose | None = Field(default=None, description="Start pose; null = chosen by text and trajectory.")
    exclude: list[BusyClip] = Field(
        default_factory=list, max_length=MAX_BUSY_CLIPS,
        description="Clips other characters play, and when: not picked over those frames (a clip is still "
        "picked where no other candidate can play, with a warning on the pick).")


class Vocabulary(BaseModel):
    """Body of GET /v1/vocabulary."""

    db_version: str = Field(description="Content hash of the motion database.")
    captions: list[str] = Field(description="Distinct clip captions, sorted.")
    model_version: str | None = Field(
        default=None, description="Digest of the retrieval artifacts, matching configuration and text encoder "
        "(part of a result's content hash).")


class Readiness(BaseModel):
    """Body of GET /readyz and /healthz."""

    status: str = Field(description="'ok' (/readyz answers 503 with the error envelope until loaded).")
    db_version: str | None = Field(default=None, description="Content hash of the loaded database.")
    frames: int | None = Field(default=None, description="Frames in the feature index (30 fps).")


__all__ = ["MAX_BUSY_CLIPS", "BusyClip", "MatchRequest", "Pick", "Readiness", "StartPose", "Vocabulary"]
