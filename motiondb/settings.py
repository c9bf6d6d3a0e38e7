"""Where the mocap comes from and where the database goes (environment: STORYMOTION_*)."""

from __future__ import annotations

from pathlib import Path

from runtime.settings import StoryMotionSettings

REPO_ROOT = Path(__file__).resolve().parent.parent


class DatabaseSettings(StoryMotionSettings):

    # Folder holding the mocap (the layout of ../shared/mocap, or any folder of BVH files).
    mocap: Path | None = None
    # Where the built database lives.
    db_dir: Path = REPO_ROOT / ".cache" / "storymotion" / "db"
    # Build caches (the extracted dataset-2 archive, downloads).
    cache_dir: Path = REPO_ROOT / ".cache" / "storymotion"
    # Public repository the dataset is downloaded from when no local copy exists.
    dataset_repository: str = "https://github.com/BandaiNamcoResearchInc/Bandai-Namco-Research-Motiondataset"
    # Licence and attribution of a mocap folder that has no LICENSE / ATTRIBUTION file.
    mocap_licence: str | None = None
    mocap_attribution: str | None = None
