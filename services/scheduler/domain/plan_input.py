"""A plan as input -> the timed Plan: the same path planner, speed table and timeline as a story.

Each PlanInput segment becomes a parser Step (steps.py) and the Timeline lays the steps out
in time, so a plan and a story that ask for the same things give the same segments. A target
position [x, z] (and a segment with its own facing) becomes a location of a copy of the scene,
named after the segment (`@plan.segments[i]`), so the visibility graph routes to it around the
obstacles like to any place; the plan's segments then name the real place or none.

Every error names the segment and the field: `plan.segments[2].target`, `plan.segments[0].place`,
`plan.segments[4].start_s`, `plan.segments` (too many). An input segment can give zero timed
segments (a walk to where the character stands) or two (an action at a place elsewhere: the
walk there, then the action); every timed segment's `source` says which input segment it is.
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING

import numpy as np

from proto.v1.plan import Plan, Scene, SceneLocation
from proto.v1.plan_input import PlanInput, PlanInputSegment
from services.scheduler.domain.errors import (
    InvalidRequest,
    NoActions,
    PlanTooLarge,
    SchedulerError,
    UnknownLocation,
)
from services.scheduler.domain.locations import LocationIndex, normalize_name
from services.scheduler.domain.obstacles import obstacle_set
from services.scheduler.domain.open_vocabulary import action_name
from services.scheduler.domain.paths import SceneGraph
from services.scheduler.domain.reachability import position_problems
from services.scheduler.domain.scene import load_scene
from services.scheduler.domain.speeds import SpeedTable
from services.scheduler.domain.steps import Step, StepKind
from services.scheduler.domain.timeline import Timeline
from services.scheduler.domain.vocabulary import ALL_ACTIONS, LOCOMOTION_ACTIONS, canonical_style

if TYPE_CHECKING:
    from proto.v1.plan import GaitSpeed
    from services.scheduler.domain.scheduler import Scheduler

SYNTHETIC_PREFIX = "@plan.segments"


def source_label(i: int) -> str:
    """The `source` of the timed segments input segment i became."""
    return f"plan.segments[{i}]"


def _field(i: int, name: str | None = None) -> str:
    return source_label(i) + (f".{name}" if name else "")


def _place(index: LocationIndex, scene: Scene, seg: PlanInputSegment, i: int) -> str | None:
    if seg.place is None:
        return None
    key = normalize_name(seg.place)
    name = index._flat.get(key) if key else None  # exact names and aliases only: a command is not prose
    if name is None:
        raise UnknownLocation(seg.place, index.names, index.nearest(seg.place), field=_field(i, "place"))
    return name


@functools.lru_cache(maxsize=8)
def _vocabulary_actions(vocabulary: tuple[str, ...]) -> frozenset[str]:
    """The action names of a vocabulary's captions (once per vocabulary, not once per segment)."""
    return frozenset(ALL_ACTIONS) | {action_name(c) for c in vocabulary}


def _check_action(seg: PlanInputSegment, i: int, vocabulary: list[str] | None) -> str:
    if seg.kind == "locomotion":
        action = seg.action or "walk"
        if action not in LOCOMOTION_ACTIONS:
            raise InvalidRequest(f"'{action}' is not a locomotion; use one of {', '.join(LOCOMOTION_ACTIONS)}.",
                                 _field(i, "action"))
        return action
    if seg.action is None:
        if seg.text is None:
            raise InvalidRequest("an action needs `action` (a vocabulary name) or `text` (a caption).",
                                 _field(i, "action"))
        return action_name(seg.text)
    if seg.action in LOCOMOTION_ACTIONS:
        raise InvalidRequest(f"'{seg.action}' is a locomotion; give it kind 'locomotion'.", _field(i, "action"))
    if seg.text is None and seg.action not in ALL_ACTIONS and seg.action not in (
            known := _vocabulary_actions(tuple(vocabulary or ()))):
        raise InvalidRequest(f"unknown action '{seg.action}' (give `text`, a caption, for another motion); "
                             f"known: {', '.join(sorted(known))}.", _field(i, "action"))
    return seg.action


def _check_segment(seg: PlanInputSegment, i: int) -> None:
    timed = isinstance(seg.duration_s, float | int)
    if seg.kind == "locomotion" and seg.place is None and seg.target is None and not timed:
        raise InvalidRequest("a locomotion with neither `place` nor `target` walks about: give `duration_s` "
                             "in seconds.", _field(i, "duration_s"))
    if seg.kind == "action" and seg.duration_s == "until_arrival":
        raise InvalidRequest("an action has no arrival; give seconds or null.", _field(i, "duration_s"))
    if seg.style is not None and canonical_style(seg.style) is None:
        raise InvalidRequest(f"unknown style '{seg.style}'.", _field(i, "style"))


def _augment(scene: Scene, plan: PlanInput, clearance_m: float) -> tuple[Scene, dict[int, str]]:
    """The scene with a location per target (and per faced place); segment index -> its name."""
    obs = obstacle_set(scene)
    extra: list[SceneLocation] = []
    names: dict[int, str] = {}
    by_name = {loc.name: loc for loc in scene.locations}
    index = LocationIndex(scene)
    for i, seg in enumerate(plan.segments):
        if seg.target is not None:
            why = position_problems(np.asarray([seg.target], dtype=np.float64), obs, clearance_m)[0]
            if why is not None:
                raise InvalidRequest(f"target {list(seg.target)} {why}.", _field(i, "target"))
            position = list(seg.target)
        elif seg.place is not None and seg.facing is not None and seg.kind == "action":
            position = list(by_name[_place(index, scene, seg, i) or ""].position)
        else:
            continue
        name = f"{SYNTHETIC_PREFIX}[{i}]"
        names[i] = name
        facing = None if seg.facing is None or seg.kind != "action" else float(seg.facing) % 360.0
        extra.append(SceneLocation.model_construct(name=name, aliases=[], position=position, facing=facing))
    if not extra:
        return scene, names
    return scene.model_copy(update={"locations": [*scene.locations, *extra]}), names


def _step(seg: PlanInputSegment, i: int, action: str, location: str | None) -> Step:
    seconds = float(seg.duration_s) if isinstance(seg.duration_s, float | int) else None
    style = canonical_style(seg.style)
    src = source_label(i)
    if seg.kind == "locomotion":
        kind: StepKind = "locomotion" if location is not None else "wander"
        return Step(kind, action, style, location, seconds, source=src, text=seg.text)
    return Step("action", action, style, location, seconds, repeats=seg.repetitions, source=src,
                text=seg.text)


def plan_from_input(scheduler: Scheduler, plan: PlanInput, scene: Scene | dict | str,
                    vocabulary: list[str] | None = None,
                    gait_speeds: list[GaitSpeed] | None = None) -> Plan:
    """Time `plan` in `scene`; raises SchedulerError subclasses naming `plan.segments[i].<field>`."""
    s = scheduler.settings
    scene = load_scene(scene, s.scheduler_clearance_m)
    if len(plan.segments) > s.scheduler_max_segments:
        raise PlanTooLarge(f"The plan has {len(plan.segments)} segments; the limit is {s.scheduler_max_segments}.",
                           "plan.segments")
    index = LocationIndex(scene)
    actions = []
    for i, seg in enumerate(plan.segments):
        _check_segment(seg, i)
        _place(index, scene, seg, i)
        actions.append(_check_action(seg, i, vocabulary))
    speeds = SpeedTable(gait_speeds)
    augmented, synthetic = _augment(scene, plan, s.scheduler_clearance_m)
    graph, _, unreachable = scheduler._scene_tools(augmented)
    real = len(scene.locations)
    for i, name in synthetic.items():
        at = real + list(synthetic.values()).index(name)
        if at in unreachable:
            what = "target" if plan.segments[i].target is not None else "place"
            raise InvalidRequest(f"{what} {list(augmented.locations[at].position)} {unreachable[at]}.",
                                 _field(i, what))
    timeline = Timeline(augmented, graph, s.scheduler_fps, s.scheduler_max_plan_s, s.scheduler_max_segments,
                        speeds, unreachable)
    for i, seg in enumerate(plan.segments):
        location = synthetic.get(i) or _place(index, scene, seg, i)
        try:
            _gap(timeline, seg, i)
            if seg.kind == "action" and seg.facing is not None and location is None:
                timeline.heading = float(seg.facing) % 360.0  # acting where it stands, facing this way
            _lay_out(timeline, _step(seg, i, actions[i], location))
        except SchedulerError as exc:
            if exc.field in (None, "story") or str(exc.field).startswith("scene.locations["):
                exc.field = _field(i, "target" if seg.target is not None else "place" if seg.place else None)
                if isinstance(exc, PlanTooLarge):
                    exc.field = "plan.segments"
            raise
        if seg.kind == "locomotion" and seg.facing is not None:
            timeline.heading = float(seg.facing) % 360.0
    timeline._fill_samples()  # once, for every segment (Timeline.run's last step)
    segments = timeline.segments
    if not segments:
        raise NoActions("The plan gives the character nothing to do (every segment was already done).",
                        "plan.segments")
    for seg_out in segments:  # synthetic places are the plan's business, not the result's
        if seg_out.location is not None and seg_out.location.startswith(SYNTHETIC_PREFIX):
            i = int(seg_out.location[len(SYNTHETIC_PREFIX) + 1:-1])
            seg_out.location = plan.segments[i].place and _place(index, scene, plan.segments[i], i)
    return Plan(
        scene=scene.name, fps=s.scheduler_fps, duration_s=segments[-1].end_s, backend="rules",
        start_position=list(scene.start.position), start_facing=scene.start.facing,
        segments=segments, warnings=timeline.warnings + speeds.warnings,
    )


def _gap(timeline: Timeline, seg: PlanInputSegment, i: int) -> None:
    """A stated start: before the timeline's end is an overlap (422); after it, walking about."""
    if seg.start_s is None:
        return
    now = timeline.frame / timeline.fps
    half = 0.5 / timeline.fps
    if seg.start_s < now - half:
        raise InvalidRequest(f"start_s {seg.start_s:g} s overlaps the previous segment, which ends at {now:g} s.",
                             _field(i, "start_s"))
    if seg.start_s > now + half:
        timeline.wander(Step("wander", "walk", None, None, seg.start_s - now, fill=True, source=source_label(i)))


def _lay_out(timeline: Timeline, step: Step) -> None:
    """Timeline.run's dispatch for one step (its path samples are filled in at the end)."""
    if step.kind == "action":
        timeline.act(step)
    elif step.location is None:
        timeline.wander(step)
    else:
        timeline.go(step, SceneGraph.location_node(timeline.names.index(step.location)), step.location)
