"""The retrieval configuration file (weight profiles and matcher parameters), typed."""

from __future__ import annotations

from pathlib import Path

import yaml
from pydantic import BaseModel, ConfigDict, Field

from proto.v1.plan import ARRIVAL_RADIUS_M
from services.retrieval.domain.features import GROUPS


class TextConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    top_k1: dict[str, int]
    max_candidates: int = Field(gt=0)
    margin: dict[str, float]
    min_similarity: float
    fallback_text: dict[str, str | None]
    cache_size: int = Field(gt=0)


class TierConfig(BaseModel):
    """The semantic tier (matcher.MotionMatcher.pick_set): per kind, the candidates whose own
    caption is within `margin` of the best are searched first; their best frame is taken
    unless its cost exceeds the whole candidate set's best by more than
    relative * wide best + absolute."""

    model_config = ConfigDict(extra="forbid")
    margin: dict[str, float]
    relative: dict[str, float]
    absolute: dict[str, float]

    def model_post_init(self, __context) -> None:  # noqa: ANN001
        for table in ("margin", "relative", "absolute"):
            for kind, value in getattr(self, table).items():
                if value < 0:
                    raise ValueError(f"semantic_tier.{table}.{kind} must be >= 0")


class OutlierConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    mad_threshold: float = Field(gt=0)
    min_candidates: int = Field(ge=1)


class MatchingConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    top_k2: int = Field(gt=0)
    choose_among: int = Field(gt=0)
    cost_tolerance: float = Field(ge=0)
    step_frames: int = Field(gt=0, le=30)
    action_start_window: int = Field(gt=0)
    min_action_frames: int = Field(gt=0)
    index_stride: int = Field(gt=0)
    continue_tolerance: float = Field(ge=0)
    # Steering (MotionMatcher.steer): a newly entered locomotion clip is turned by at most this
    # many degrees so its next `steer_lookahead` frames head where the plan wants to be; 0 = off.
    steer_max_deg: float = Field(0.0, ge=0, le=90)
    # ... and the first clip of a locomotion segment by at most this (a walk that starts by
    # turning back: the transition turns the body, the path follower the rest).
    steer_first_deg: float = Field(180.0, ge=0, le=180)
    steer_lookahead: int = Field(30, gt=0)
    # A locomotion clip that travels more than this many degrees off the plan's angle between
    # facing and route is turned by the difference (services.retrieval.domain.travel_offset);
    # 180 = never.
    travel_offset_min_deg: float = Field(180.0, ge=0, le=180)
    # A locomotion pick comes from a frame whose clip moves at least this share of the wanted
    # speed over the next second, when the search found any (segment_walker._fast_enough).
    min_speed_ratio: float = Field(0.0, ge=0, le=1)
    # A locomotion pick of a segment whose story states its speed plays its clip at the rate
    # that reaches it, within [rate_min, rate_max] (segment_walker.SegmentWalker._playback_rate);
    # rates within rate_tolerance of 1 play as captured. 1 and 1 = never retimed.
    rate_min: float = Field(1.0, gt=0, le=1)
    rate_max: float = Field(1.0, ge=1, le=4)
    rate_tolerance: float = Field(0.03, ge=0, lt=1)


class FollowConfig(BaseModel):
    """The path follower's root corrections (path_follower.FollowParams)."""

    model_config = ConfigDict(extra="forbid")
    position_half_life_s: float = Field(gt=0)
    rotation_half_life_s: float = Field(gt=0)
    max_velocity_ratio: float = Field(ge=0)
    min_adjust_mps: float = Field(ge=0)
    max_distance_m: float = Field(gt=0)
    max_turn_dps: float = Field(gt=0)
    min_progress_ratio: float = Field(ge=0, le=1)
    max_turn_accel_dps2: float = Field(gt=0)
    pace_ratio: float = Field(0.0, ge=0, le=1)
    pace_half_life_s: float = Field(0.5, gt=0)


class ArrivalConfig(BaseModel):
    """When a segment ends (segment_walker)."""

    model_config = ConfigDict(extra="forbid")
    radius_m: float = Field(gt=0, le=ARRIVAL_RADIUS_M)  # never end farther than the protocol calls arrived
    anchor_radius_m: float = Field(gt=0)
    max_time_factor: float = Field(ge=1)
    extra_s: float = Field(ge=0)
    far_cost: float = Field(gt=0)


class RetrievalConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    profiles: dict[str, dict[str, float]]
    text: TextConfig
    semantic_tier: TierConfig | None = None  # absent: no tier, the whole candidate set decides
    outliers: OutlierConfig
    matching: MatchingConfig
    follow: FollowConfig
    arrival: ArrivalConfig

    def model_post_init(self, __context) -> None:  # noqa: ANN001
        for name in ("locomotion", "action"):
            if name not in self.profiles:
                raise ValueError(f"profiles.{name} missing from the retrieval config")
            if name not in self.text.top_k1 or self.text.top_k1[name] <= 0:
                raise ValueError(f"text.top_k1.{name} must be a positive count")
        for name, weights in self.profiles.items():
            unknown = set(weights) - set(GROUPS)
            if unknown or set(weights) != set(GROUPS):
                raise ValueError(f"profiles.{name} must give exactly the groups {GROUPS}, got {sorted(weights)}")
            if any(w < 0 for w in weights.values()):
                raise ValueError(f"profiles.{name}: weights must be >= 0")


def load_config(path: Path) -> RetrievalConfig:
    # libyaml's safe loader where PyYAML has it: the same document, 10x faster than the Python one (CLI start)
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    return RetrievalConfig.model_validate(yaml.load(Path(path).read_text(), Loader=loader))  # a safe loader
