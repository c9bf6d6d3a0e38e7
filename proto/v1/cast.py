"""A story with several characters: one timed plan per character, in one shared clock.

A story with one character plans to a plain `proto.v1.plan.Plan`, exactly as before; a story
with two or more to a `CastPlan`. Each member's `plan` is a complete single-character Plan
(its own start pose, segments from t = 0, the same scene and fps), so every stage that takes a
Plan takes a member's plan unchanged. Times in all members' plans share one clock: t = 3 s is
the same instant for every character. `interactions` record what ties the tracks together
(who meets, follows or faces whom, and when), so the generator and the benchmark can check them.

Stable contract (v1): fields may be added with defaults, never renamed or removed.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from motioncore import CANONICAL_FPS
from proto.v1.plan import MAX_CHARACTERS, MAX_PLAN_TEXT_CHARS, Plan, SceneName

# Hips of two characters stay at least this far apart (ground distance) at every frame, metres.
MIN_HIP_SEPARATION_M = 0.5

InteractionKind = Literal["walk_to", "follow", "face", "meet", "wait_for", "after"]


class CastMember(BaseModel):
    """One character of the story and its track."""

    model_config = ConfigDict(extra="forbid")

    name: SceneName = Field(description="The character's name as the story first gives it, e.g. 'Anna' or "
                            "'the old man'; unique in the cast; keys `Scene.starts` and output files.")
    mentions: list[str] = Field(default_factory=list, max_length=64,
                                description="Other words the story uses for this character ('he', 'the other').")
    style: str | None = Field(default=None, max_length=64,
                              description="Motion style the story gives this character (e.g. 'old'); null = any.")
    plan: Plan = Field(description="This character's timed plan, from its own start pose, on the shared clock.")


class Interaction(BaseModel):
    """A relation between two characters' tracks that the story states."""

    model_config = ConfigDict(extra="forbid")

    kind: InteractionKind = Field(description="'walk_to' / 'follow' (keeps behind at a distance) / 'face' "
                                  "(turned to the other, e.g. bows to, waves at) / 'meet' (both arrive; the "
                                  "earlier one waits facing the other) / 'wait_for' / 'after' (starts when "
                                  "the other's segment ends).")
    character: SceneName = Field(description="The acting character (a CastMember name).")
    other: SceneName = Field(description="The character acted on or with (a CastMember name).")
    segment: int = Field(ge=0, description="Index of the acting character's segment that carries it.")
    other_segment: int | None = Field(default=None, ge=0,
                                      description="Index of the other's segment it refers to, where there is one.")
    place: str | None = Field(default=None, max_length=64, description="Where, for 'meet' (a location name).")
    at_s: float | None = Field(default=None, ge=0, description="When it happens in the plan, seconds.")
    source: str | None = Field(default=None, max_length=MAX_PLAN_TEXT_CHARS,
                               description="The words of the story it came from.")


class CastPlan(BaseModel):
    """Plans of two or more characters in one scene and one clock."""

    model_config = ConfigDict(extra="forbid")

    version: Literal["v1"] = Field(default="v1", description="Protocol version.")
    kind: Literal["cast"] = Field(default="cast", description="Discriminator against a single Plan.")
    scene: str = Field(description="Name of the scene every member's plan is grounded in.")
    fps: float = Field(default=CANONICAL_FPS, gt=0, description="Sample rate shared by every member's plan.")
    duration_s: float = Field(ge=0, description="The latest end time over the members' plans, seconds.")
    backend: Literal["rules", "llm"] = Field(description="Parser that produced the tracks.")
    characters: list[CastMember] = Field(min_length=2, max_length=MAX_CHARACTERS,
                                         description="The characters, in order of first mention.")
    interactions: list[Interaction] = Field(default_factory=list, max_length=10_000,
                                            description="Relations between tracks the story states.")
    warnings: list[str] = Field(default_factory=list, description="Things a person should know.")


__all__ = ["MAX_CHARACTERS", "MIN_HIP_SEPARATION_M", "CastMember", "CastPlan", "Interaction", "InteractionKind"]
