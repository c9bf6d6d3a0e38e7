"""Retrieval settings (environment variables with the STORYMOTION_ prefix).

Tuning knobs (weight profiles, K1/K2, thresholds) live in the YAML file `retrieval_config`
points at (default: services/retrieval/config.yaml), not here and not in code.
"""

from __future__ import annotations

from pathlib import Path

from pydantic import Field

from motiondb.settings import REPO_ROOT
from runtime.settings import StoryMotionSettings

DEFAULT_CONFIG = Path(__file__).resolve().parent / "config.yaml"


class RetrievalSettings(StoryMotionSettings):

    db_dir: Path = Field(default=REPO_ROOT / ".cache" / "storymotion" / "db", description="Motion database folder.")
    retrieval_config: Path = Field(
        default=DEFAULT_CONFIG, description="YAML file of weight profiles and matcher parameters."
    )
    retrieval_artifacts: Path | None = Field(
        default=None, description="Folder of derived artifacts; default <db_dir>/retrieval."
    )
    retrieval_build_if_missing: bool = Field(
        default=True, description="Build missing artifacts (embeddings, features, autoencoder) at load time."
    )
    retrieval_ae_epochs: int = Field(default=6, gt=0, description="Autoencoder training epochs.")
    retrieval_max_text_chars: int = Field(default=200, gt=0, description="Longest accepted segment text.")
    retrieval_max_plan_s: float = Field(default=3600.0, gt=0, description="Longest accepted plan, seconds.")
    retrieval_host: str = Field(
        default="127.0.0.1", description="HTTP bind address of `storymotion service retrieval`."
    )
    retrieval_port: int = Field(default=8002, description="HTTP port of `storymotion service retrieval`.")
    retrieval_threads: int = Field(
        default=1,
        gt=0,
        description="FAISS search threads, and torch threads of `train features` (the CPUs are shared).",
    )

    def artifacts_dir(self) -> Path:
        return self.retrieval_artifacts or (Path(self.db_dir) / "retrieval")
