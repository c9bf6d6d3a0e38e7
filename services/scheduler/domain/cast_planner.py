"""A story with several characters -> CastPlan: one single-character Plan per character, on one
clock.

Each character's clauses (characters.py) are read by the one-character reader (story_reader:
the same steps a story about that character alone would give) and laid out by the one
Timeline from the character's start (Scene.starts, else spread near `start`). What the
clauses say about time ties the tracks: a sentence starts when the one before it has ended
(everyone's part of it); clauses of one sentence with different subjects start together
("Anna waves and Ben bows"); "while", "as", "meanwhile", "at the same time" start together
with their partner (a wait of no stated length lasts as long as the partner's part); "after
Anna leaves" starts when her part ends; "then" waits for everything before. A character with
nothing to do meanwhile stands ('fill' segments), and every track lasts until the last one
ends. The interactions (walk to, follow, meet, face, wait for) are cast_interactions.py's;
the plan-level spacing (hips apart at every frame) is cast_spacing.py's.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from proto.v1.cast import CastMember, CastPlan, Interaction
from proto.v1.plan import MAX_CHARACTERS, Plan, Scene
from services.scheduler.domain import cast_interactions as ci
from services.scheduler.domain.cast_spacing import keep_apart
from services.scheduler.domain.cast_tracks import START_SPACING_M, SYNTHETIC_PREFIX, Track, spread_starts
from services.scheduler.domain.characters import CastClause, CastReading, ClauseInteraction, read_cast
from services.scheduler.domain.errors import NoActions
from services.scheduler.domain.language_model import LanguageModel
from services.scheduler.domain.locations import LocationIndex
from services.scheduler.domain.motion_language import MotionLimits, standing_captions
from services.scheduler.domain.open_vocabulary import CaptionMatcher, resolve_open_steps
from services.scheduler.domain.paths import SceneGraph
from services.scheduler.domain.speeds import SpeedTable
from services.scheduler.domain.steps import Step
from services.scheduler.domain.story_reader import read_story
from services.scheduler.domain.timeline import Timeline
from services.scheduler.settings import SchedulerSettings

# the scene's path graph, location index and unreachable places of a scene (Scheduler._scene_tools)
SceneTools = Callable[[Scene], tuple[SceneGraph, LocationIndex, dict[int, str]]]
# reads one character's clauses: (name, their texts joined, [(offset in it, clause text after its subject)])
# -> (steps with spans in the joined text, warnings); None = the one-character rules reader (llm_cast.py: the
# LLM's)
ClauseReader = Callable[[str, str, list[tuple[int, str]]], tuple[list[Step], list[str]]]


def _predicate(lo: int, clause: CastClause) -> tuple[int, str]:
    """(offset, words) of a clause after its subject ("walks to the bench"), where the parse
    found one; else the whole clause. A reader asked about one character's clause needs no
    name: a small model's quote starts at the name and stops there."""
    pred = clause.predicate.strip()
    if pred and clause.text.endswith(pred):
        return lo + len(clause.text) - len(pred), pred
    return lo, clause.text


def find_cast(story: str, scene: Scene, language: LanguageModel) -> CastReading:
    """The story's characters and clauses (characters.read_cast) for this scene's places."""
    return read_cast(story, language, LocationIndex(scene), MAX_CHARACTERS)


class CastPlanner:
    """Lays out a CastReading in a scene: one Track per character, then the spacing pass."""

    def __init__(self, settings: SchedulerSettings, scene: Scene, tools: SceneTools, speeds: SpeedTable,
                 language: LanguageModel, triggers: dict[str, str] | None, vocabulary: list[str] | None,
                 matcher: CaptionMatcher | None, reader: ClauseReader | None = None) -> None:
        self.s, self.scene, self.tools, self.speeds = settings, scene, tools, speeds
        self.reader = reader
        self.language, self.triggers, self.vocabulary, self.matcher = language, triggers, vocabulary, matcher
        self.fps = settings.scheduler_fps
        self.warnings: list[str] = []

    # ------------------------------------------------------------------ tracks
    def _track(self, name: str, start: object) -> Track:
        scene = self.scene.model_copy(update={"start": start})
        graph, _, unreachable = self.tools(scene)
        s = self.s
        timeline = Timeline(scene, graph, s.scheduler_fps, s.scheduler_max_plan_s, s.scheduler_max_segments,
                            self.speeds, unreachable)
        return Track(name, scene, timeline, s.scheduler_clearance_m)

    def _read(self, reading: CastReading, name: str) -> dict[int, list[Step]]:
        """Clause index -> the steps the one-character reader gives this character's clauses, read
        as one story (so 'there', 'back' and 'home' keep their meaning per character)."""
        mine = [c for c in reading.clauses if name in c.subjects and c.text]
        text, where = "", []
        for c in mine:
            where.append((len(text), c))
            text += c.text + ". "
        if not text:
            return {}
        if self.reader is not None:
            read, w0 = self.reader(name, text, [_predicate(lo, c) for lo, c in where])
        else:
            parsed = read_story(text, LocationIndex(self.scene), self.language,
                                MotionLimits(self.s.scheduler_max_step_s), self.triggers)
            read, w0 = parsed.steps, parsed.warnings
        steps, w1 = resolve_open_steps(read, self.vocabulary or [], self.matcher,
                                       self.s.scheduler_open_vocabulary_floor)
        steps, w2 = standing_captions(steps, self.vocabulary)
        self._reader_warnings[name] = w0 + w1 + w2
        out: dict[int, list[Step]] = {}
        last = mine[0]
        for st in steps:
            clause, at = last, 0
            if st.span is not None:
                for lo, c in where:
                    if lo <= st.span[0] < lo + len(c.text) + 2:
                        clause, at = c, lo
            last = clause
            span = None if st.span is None else (clause.story_offset(st.span[0] - at),
                                                 clause.story_offset(max(st.span[1] - at - 1, 0)) + 1)
            style = st.style or self._styles.get(name)  # "the old man" walks old all story long
            out.setdefault(clause.index, []).append(replace(st, span=span, style=style))
        return out

    # ------------------------------------------------------------------ the cast
    def plan(self, reading: CastReading, backend: str) -> CastPlan:
        names = reading.names()
        starts = spread_starts(self.scene, names, self.s.scheduler_clearance_m)
        unknown = sorted(set(self.scene.starts or {}) - {n.lower() for n in names} - set(names),
                         key=str.lower)
        if unknown:
            self.warnings.append(f"Scene starts for {', '.join(unknown)}: nobody of that name is in the story.")
        self.tracks = {n: self._track(n, starts[n]) for n in names}
        self._reader_warnings: dict[str, list[str]] = {}
        self._styles = {c.name: c.style for c in reading.characters if c.style}
        self._reserved: dict[str, tuple[str, str]] = {}  # name -> (place, its spot there) of a group clause
        steps = {n: self._read(reading, n) for n in names}
        ties: list[ci.Tie] = []
        times: dict[int, tuple[int, int]] = {}  # clause -> (start, end) frames
        sentence_start: dict[int, int] = {}
        for clause in _order(reading.clauses):
            clock = max((e for _, e in times.values()), default=0)
            base = sentence_start.setdefault(clause.sentence, clock)
            barrier = self._barrier(clause, reading, times, clock, base)
            ties += self._lay_out(clause, steps, barrier, times)
            if clause.relation == "with" and clause.partner in times:
                self._stretch_waits(clause, reading.clauses[clause.partner], steps, times)
        if not any(t.timeline.segments for t in self.tracks.values()):
            raise NoActions("The story gives its characters nothing the scheduler can play.", "story")
        end = max(t.frame for t in self.tracks.values())
        for t in self.tracks.values():
            t.idle_until(end)
            t.timeline._fill_samples()
        plans = {n: self._plan(t) for n, t in self.tracks.items()}
        plans, notes = keep_apart(plans, ties, self.s.scheduler_clearance_m, self.scene)
        self.warnings += notes
        members = [CastMember(name=c.name, mentions=c.mentions[:64], style=c.style, plan=plans[c.name])
                   for c in reading.characters]
        interactions = [_interaction(t, plans) for t in ties if t.segment is not None]
        for n, w in self._reader_warnings.items():
            self.warnings += [f"{n}: {x}" for x in w]
        return CastPlan(scene=self.scene.name, fps=self.fps, duration_s=max(p.duration_s for p in plans.values()),
                        backend=backend, characters=members, interactions=interactions,  # type: ignore[arg-type]
                        warnings=reading.warnings + self.warnings)

    def _plan(self, track: Track) -> Plan:
        t = track.timeline
        for seg in t.segments:
            if seg.location is not None and seg.location.startswith(SYNTHETIC_PREFIX):
                seg.location = track.real.get(seg.location)
        return Plan(scene=self.scene.name, fps=self.fps, duration_s=t.frame / self.fps, backend="rules",
                    start_position=list(track.scene.start.position), start_facing=track.scene.start.facing,
                    segments=t.segments, warnings=self._reader_warnings.get(track.name, []) + t.warnings
                    + self.speeds.warnings)

    def _barrier(self, clause: CastClause, reading: CastReading, times: dict[int, tuple[int, int]],
                 clock: int, base: int) -> int:
        """The earliest frame the clause may start at (see the module's docstring)."""
        if clause.relation == "clock":
            barrier = clock
        elif clause.relation == "with" and clause.partner is not None and clause.partner in times:
            barrier = times[clause.partner][0]
        elif clause.relation == "before" and clause.partner is not None and clause.partner in times:
            barrier = times[clause.partner][1]
        else:
            barrier = base
        for other in reading.clauses:  # "after Anna leaves, Ben ...": Ben's clause waits for hers
            if other.relation == "after" and other.partner == clause.index and other.index in times:
                barrier = max(barrier, times[other.index][1])
        return barrier

    def _lay_out(self, clause: CastClause, steps: dict[str, dict[int, list[Step]]], barrier: int,
                 times: dict[int, tuple[int, int]]) -> list[ci.Tie]:
        ties: list[ci.Tie] = []
        meet = next((i for i in clause.interactions if i.kind == "meet"), None)
        follow = next((i for i in clause.interactions if i.kind == "follow"), None)
        people = list(clause.subjects) + ([n for n in meet.others if n not in clause.subjects] if meet else [])
        starts = []
        for name in people:
            track = self.tracks[name]
            start = barrier
            if follow is not None and follow.others and name in clause.subjects:
                start = min(start, self._last_start(follow.others[0], times))  # follows the leader's last move
            track.idle_until(start, source="")
            starts.append(track.frame)
        items = self._items(clause, steps)
        self._share_place(clause)
        cut = meet.at if meet is not None else None
        for name in clause.subjects:
            self._do(name, items, clause, ties, None, cut)
        if meet is not None:
            ties += self._meet(people, meet, clause)
            for name in clause.subjects:
                self._do(name, items, clause, ties, cut, None)
        ends = [self.tracks[n].frame for n in people]
        if people:
            times[clause.index] = (min(starts), max(ends))
        else:
            now = barrier
            times[clause.index] = (now, now)
        return ties

    def _items(self, clause: CastClause, steps: dict[str, dict[int, list[Step]]]
               ) -> list[tuple[int, ClauseInteraction]]:
        """(story offset, interaction) of the clause's own ties, in story order; the subjects'
        steps of the clause kept for _do."""
        out: list[tuple[int, ClauseInteraction]] = []
        for i in clause.interactions:
            if i.kind in ("walk_to", "follow", "wait_for"):
                out.append((i.at, i))
        self._clause_steps = {n: steps.get(n, {}).get(clause.index, []) for n in clause.subjects}
        return sorted(out, key=lambda x: x[0])

    def _do(self, name: str, items: list[tuple[int, ClauseInteraction]], clause: CastClause, ties: list[ci.Tie],
            after: int | None, before: int | None) -> None:
        """The character's steps of the clause and its own interactions, in story order (only
        those whose words lie between `after` and `before`, story offsets, where given)."""
        track = self.tracks[name]
        queue: list[tuple[int, int, Step | ClauseInteraction]] = [
            (st.span[1] if st.span else clause.span[0], 0, st) for st in self._clause_steps.get(name, [])]
        queue += [(at, 1, it) for at, it in items]
        queue = [q for q in queue if (after is None or q[0] > after) and (before is None or q[0] < before)]
        # the interactions placed by their words; steps whose words come first go first
        faces = [i for i in clause.interactions if i.kind == "face"]
        done_steps = set()
        for _at, _, item in sorted(queue, key=lambda x: (x[0], x[1])):
            if isinstance(item, Step):
                if id(item) in done_steps:
                    continue
                done_steps.add(id(item))
                n_before = len(track.timeline.segments)
                track.timeline.step(self._own_spot(track, item))
                track._plan_cache = None
                acted = len(track.timeline.segments) > n_before and track.timeline.segments[-1].kind == "action"
                for f in faces[:1] if acted else []:  # a gesture of the clause turned to whom it is for
                    others = [o for o in (f.others or clause.subjects) if o != name]
                    if others:
                        ci.face(track, self.tracks[others[0]])
                        seg = track.timeline.segments[-1]
                        ties.append(ci.Tie("face", name, others[0], seg, None, None, seg.start_s, f.source))
                continue
            inter = item
            if not inter.others:
                continue
            other = self.tracks[inter.others[0]]
            walk = Step("locomotion", "walk", None, None, None, source=inter.source)
            kind = inter.kind
            bystanders = [t for t in self.tracks.values() if t is not track and t is not other]
            if kind == "walk_to":
                ties.append(ci.walk_to(track, other, walk, bystanders))
            elif kind == "follow":
                place = inter.place
                if place is not None and other.frame <= track.frame and other.timeline.place != place:
                    # "Ben follows Anna to the gate": she goes there, he behind her
                    other.idle_until(track.frame)
                    other.timeline.step(self._own_spot(other, Step("locomotion", "walk", None, place, None,
                                                                    source=inter.source)))
                    other._plan_cache = None
                ties.append(ci.follow(track, other, walk, bystanders))
            elif kind == "wait_for":
                ties.append(ci.wait_for(track, other, inter.source))

    def _share_place(self, clause: CastClause) -> None:
        """"Anna and Ben walk to the kiosk": each gets a spot of a row there (row_spots)."""
        if len(clause.subjects) < 2:
            return
        firsts = {n: next((st.location for st in self._clause_steps.get(n, []) if st.location is not None
                           and not st.back and not st.to_start), None) for n in clause.subjects}
        places = {p for p in firsts.values() if p is not None}
        for place in places:
            names = [n for n, p in firsts.items() if p == place]
            if len(names) < 2:
                continue
            loc = next(x for x in self.scene.locations if x.name == place)
            spots = ci.row_spots([self.tracks[n] for n in names], np.asarray(loc.position, dtype=np.float64),
                                 START_SPACING_M)
            if spots is None:
                continue
            for n, spot in zip(names, spots, strict=True):
                self._reserved[n] = (place, self.tracks[n].place_at(spot, loc.facing, place))

    def _own_spot(self, track: Track, step: Step) -> Step:
        """The step with a spot of the character's own where another character stands at the
        place it goes to (1 m from them, on its side), or the spot it already took there."""
        if step.location is None or step.to_start or step.back:
            return step
        here = track.timeline.place
        if here is not None and track.real.get(here) == step.location:
            return replace(step, location=here)
        kept = self._reserved.get(track.name)
        if kept is not None and kept[0] == step.location:
            del self._reserved[track.name]
            return replace(step, location=kept[1])
        loc = next(x for x in track.scene.locations if x.name == step.location)
        point = np.asarray(loc.position, dtype=np.float64)
        now = track.frame / self.fps  # where the others end up, and where they are as it sets off
        others = [p for t in self.tracks.values() if t is not track for p in (t.pos, t.position_at(now))]
        if all(np.hypot(*(o - point)) >= ci.WALK_TO_GAP_M for o in others):
            return step
        for r in (ci.WALK_TO_GAP_M, 1.5 * ci.WALK_TO_GAP_M, 2 * ci.WALK_TO_GAP_M):
            first = ci.facing_between(point, track.pos)
            for p in ci.ring(point, r, first):
                if track.free(p) and all(np.hypot(*(o - p)) >= ci.WALK_TO_GAP_M for o in others):
                    return replace(step, location=track.place_at(p, loc.facing, loc.name))
        return step

    def _meet(self, people: list[str], meet: ClauseInteraction, clause: CastClause) -> list[ci.Tie]:
        tracks = [self.tracks[n] for n in people]
        if len(tracks) < 2:
            return []
        place = meet.place
        if place is not None:
            loc = next(x for x in self.scene.locations if x.name == place)
            center = np.asarray(loc.position, dtype=np.float64)
        else:
            center = np.mean([t.pos for t in tracks], axis=0)
            if not tracks[0].free(center):
                center = tracks[0].pos.copy()
        frame = max(t.frame for t in tracks)
        for t in tracks:
            t.idle_until(frame)
        step = Step("locomotion", "walk", None, place, None, source=meet.source, span=clause.span)
        return ci.meet(tracks, place, center, step)

    def _last_start(self, name: str, times: dict[int, tuple[int, int]]) -> int:
        """When the character's last movement began (a follower sets off with it)."""
        t = self.tracks[name].timeline
        for seg in reversed(t.segments):
            if seg.kind == "locomotion":
                return int(round(seg.start_s * self.fps))
        return t.frame

    def _stretch_waits(self, clause: CastClause, partner: CastClause, steps: dict[str, dict[int, list[Step]]],
                       times: dict[int, tuple[int, int]]) -> None:
        """"Anna waits at the bench while Ben runs": a wait of no stated length lasts until the
        partner's part ends."""
        end = max(times[clause.index][1], times[partner.index][1])
        for c in (clause, partner):
            for n in c.subjects:
                t = self.tracks[n].timeline
                if not t.segments:
                    continue
                last = t.segments[-1]
                if last.action == "stand" and last.duration_source == "default" and t.frame < end:
                    gap = end - t.frame
                    last.end_s = (int(round(last.end_s * self.fps)) + gap) / self.fps
                    t.frame += gap
                    self.tracks[n]._plan_cache = None
        times[clause.index] = (times[clause.index][0], max(self.tracks[n].frame for n in clause.subjects)
                               if clause.subjects else times[clause.index][1])


def _order(clauses: list[CastClause]) -> list[CastClause]:
    """Clauses in the order they happen: a subordinate 'after' clause before its main one."""
    out = list(clauses)
    for c in clauses:
        if c.relation == "after" and c.partner is not None and c.partner < c.index:
            out.remove(c)
            out.insert(out.index(clauses[c.partner]), c)
        if c.relation == "before" and c.partner is not None and c.partner > c.index:
            out.remove(c)
            out.insert(out.index(clauses[c.partner]) + 1, c)
    return out


def _interaction(tie: ci.Tie, plans: dict[str, Plan]) -> Interaction:
    def index(name: str, seg: object) -> int | None:
        if seg is None:
            return None
        return next((i for i, s in enumerate(plans[name].segments) if s is seg), None)

    seg = tie.segment
    # when it happens, read after the spacing pass may have moved it: an arrival, or a start
    at = None if seg is None else (seg.end_s if tie.kind in ("walk_to", "meet", "wait_for") else seg.start_s)
    return Interaction(kind=tie.kind, character=tie.character, other=tie.other,  # type: ignore[arg-type]
                       segment=index(tie.character, tie.segment) or 0,
                       other_segment=index(tie.other, tie.other_segment), place=tie.place,
                       at_s=None if at is None else round(at, 4), source=tie.source[:2000] or None)


def plan_cast(story: str, scene: Scene, reading: CastReading, settings: SchedulerSettings, tools: SceneTools,
              speeds: SpeedTable, language: LanguageModel, triggers: dict[str, str] | None,
              vocabulary: list[str] | None, matcher: CaptionMatcher | None, backend: str = "rules",
              reader: ClauseReader | None = None) -> CastPlan:
    """The CastPlan of a story whose reading has two or more characters (`reader`: who reads
    each character's clauses into steps; None = the rules)."""
    planner = CastPlanner(settings, scene, tools, speeds, language, triggers, vocabulary, matcher, reader)
    return planner.plan(reading, backend)
