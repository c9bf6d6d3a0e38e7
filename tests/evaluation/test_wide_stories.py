"""The wide story split (bench/stories/wide.json): new stories in two new scene
layouts (bench/stories/scenes) and in park and plaza, a validation and a frozen test split;
every story plans (embedded rules parser) to places of its scene with a gesture at each."""

from __future__ import annotations

from pathlib import Path

from evaluation.stories import REPO, load_scene, load_stories
from proto.v1.plan import Scene
from services.scheduler.domain import Scheduler

WIDE = REPO / "bench" / "stories" / "wide.json"


def test_the_wide_split_has_its_splits_and_new_layouts() -> None:
    stories = load_stories("all", None, Path(WIDE))
    assert [s.split for s in stories].count("validation") == 6 and [s.split for s in stories].count("test") == 12
    assert {"harbour", "garden-maze"} <= {s.scene for s in stories}
    assert len({s.id for s in stories}) == len(stories)


def test_every_wide_story_plans_walks_and_gestures_at_its_places() -> None:
    scheduler = Scheduler()
    for story in load_stories("all", None, Path(WIDE)):
        scene = Scene.model_validate(load_scene(story.scene))
        plan = scheduler.plan(story.text, scene, "rules")
        names = {loc.name for loc in scene.locations}
        kinds = [s.kind for s in plan.segments]
        assert kinds.count("locomotion") >= 3 and kinds.count("action") >= 2, story.id
        assert all(s.location in names for s in plan.segments if s.kind == "locomotion"), story.id
        assert not plan.warnings, (story.id, plan.warnings)
