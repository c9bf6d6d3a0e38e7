"""What ties two characters' tracks, laid out on their Timelines: walking to someone (where
they will be on arrival), following someone (their path, a distance behind), meeting (both
arrive at once: the earlier one waits before setting off), waiting for someone, facing
someone (a bow or a wave turned toward them).

Each returns the record of what it did (`Tie`), its segments held by identity so the indices
can be read after the spacing pass has inserted waits."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from proto.v1.plan import Segment
from services.scheduler.domain.cast_tracks import Track, facing_between
from services.scheduler.domain.paths import SceneGraph, arc_lengths, smooth
from services.scheduler.domain.steps import Step

WALK_TO_GAP_M = 1.0  # "walks to Ben" stops this far from him (hips stay clear of each other)
FOLLOW_GAP_M = 1.5  # "follows Anna" keeps this far behind her along her path
MEET_GAP_M = 1.2  # people who meet stand this far apart, facing each other
FOLLOW_CATCH_UP = 1.3  # a follower may go this much faster than its gait's steady speed to close up


@dataclass
class Tie:
    kind: str  # proto.v1.cast.InteractionKind
    character: str
    other: str
    segment: Segment | None
    other_segment: Segment | None = None
    place: str | None = None
    at_s: float | None = None
    source: str = ""


def ring(center: np.ndarray, radius: float, first: float, n: int = 12) -> list[np.ndarray]:
    """Points around `center` at `radius`, starting at facing `first` (degrees), alternating sides."""
    out = []
    for k in range(n):
        step = (k + 1) // 2 * (1 if k % 2 else -1) * 360.0 / n
        a = math.radians(first + step)
        out.append(center + radius * np.array([math.sin(a), math.cos(a)]))
    return out


def _spot_near(track: Track, center: np.ndarray, radius: float, toward: np.ndarray,
               taken: list[np.ndarray] | None = None) -> np.ndarray | None:
    """A free point `radius` from `center`, on the side of `toward` if free, else around it,
    at least WALK_TO_GAP_M from every point of `taken` (where others stand)."""
    first = facing_between(center, toward) if np.hypot(*(toward - center)) > 1e-6 else 0.0
    for r in (radius, radius * 1.5, radius * 2.0):
        for p in ring(center, r, first):
            if track.free(p) and all(np.hypot(*(p - q)) >= WALK_TO_GAP_M for q in taken or []):
                return p
    return None


def row_spots(tracks: list[Track], center: np.ndarray, spacing: float = MEET_GAP_M) -> list[np.ndarray] | None:
    """Spots for several characters going to one place: a row `spacing` apart across their way
    in, at the place (or nearer them where that is not free), each on its own side so that no
    two ways in cross. None when there is no such row."""
    mean = np.mean([t.pos for t in tracks], axis=0)
    u = mean - center
    u = u / np.hypot(*u) if np.hypot(*u) > 1e-6 else np.array([0.0, -1.0])
    v = np.array([u[1], -u[0]])
    order = sorted(range(len(tracks)), key=lambda i: float(np.dot(tracks[i].pos - center, v)))
    n = len(tracks)
    for back in np.arange(0.0, 3.01, 0.5):
        spots: list[np.ndarray] = [np.zeros(2)] * n
        for k, i in enumerate(order):
            spots[i] = center + u * back + v * (k - (n - 1) / 2) * spacing
        if all(t.free(p) for t, p in zip(tracks, spots, strict=True)):
            return spots
    return None


def walk_to(track: Track, other: Track, step: Step, bystanders: list[Track] | None = None) -> Tie:
    """Walk to where `other` will be on arrival (a few iterations: their position at the guessed
    arrival time), stopping WALK_TO_GAP_M short of them (and as far from where `bystanders`
    end up), then face them."""
    start = track.frame
    arrive = start
    name = None
    target = other.position_at(start / track.fps)
    last: np.ndarray | None = None
    for _ in range(3):
        target = other.position_at(arrive / track.fps)
        if last is not None and np.hypot(*(target - last)) < 0.2:
            break  # they will be where the walk already goes
        spot = _spot_near(track, target, WALK_TO_GAP_M, track.pos, [b.pos for b in bystanders or []])
        if spot is None:
            break
        name, last = track.place_at(spot), target
        arrive = start + track.trial_frames(step, name)
    tie = Tie("walk_to", track.name, other.name, None, source=step.source)
    if name is None:
        track.timeline.warnings.append(f"'{step.source}': no free place near {other.name}; left out.")
        return tie
    before = len(track.timeline.segments)
    track.go_to(step, name)
    if len(track.timeline.segments) > before:
        tie.segment = track.timeline.segments[-1]
        tie.at_s = track.frame / track.fps
    face = track.face(other.position_at(track.frame / track.fps))
    if face is not None:
        track.timeline.heading = face
    return tie


def wait_for(track: Track, other: Track, source: str) -> Tie:
    """Stand until `other`'s track so far ends (they have done what the story said), facing them."""
    face = track.face(other.pos)
    seg = track.idle(other.frame - track.frame, face, source)
    return Tie("wait_for", track.name, other.name, seg, other.timeline.segments[-1] if other.timeline.segments
               else None, at_s=track.frame / track.fps, source=source)


def meet(tracks: list[Track], place: str | None, center: np.ndarray, step: Step) -> list[Tie]:
    """Everyone walks to a spot of their own around `center` (MEET_GAP_M apart); the walks are
    timed to end together: who would arrive first waits before setting off. Each then faces the
    others (the centre)."""
    n = len(tracks)
    radius = MEET_GAP_M / 2 if n == 2 else MEET_GAP_M / (2 * math.sin(math.pi / n))
    order = sorted(range(n), key=lambda i: facing_between(center, tracks[i].pos))
    base = facing_between(center, tracks[order[0]].pos) if np.hypot(*(tracks[order[0]].pos - center)) > 1e-6 else 0
    if n == 2 and np.hypot(*(tracks[0].pos - tracks[1].pos)) > 1e-6:
        # two: each stops on the side it is on as seen from the other, so neither crosses the other's way
        order, base = [0, 1], facing_between(tracks[1].pos, tracks[0].pos)
    spots: list[np.ndarray] | None = None
    for turn in range(0, 360, 30):
        cand = [center + radius * np.array([math.sin(math.radians(base + turn + 360.0 * k / n)),
                                            math.cos(math.radians(base + turn + 360.0 * k / n))]) for k in range(n)]
        if all(tracks[order[k]].free(cand[k]) for k in range(n)):
            spots = [np.zeros(2)] * n
            for k in range(n):
                spots[order[k]] = cand[k]
            break
    if spots is None:
        spots = []
        for t in tracks:  # no ring fits: each the nearest free spot around, or where it stands
            spot = _spot_near(t, center, radius, t.pos, spots)
            spots.append(spot if spot is not None else t.pos.copy())
    names = [t.place_at(s, real=place) for t, s in zip(tracks, spots, strict=True)]
    walks: list[Segment | None] = []
    froms = [t.pos.copy() for t in tracks]  # where each sets off (and who arrives first waits)
    for t, name in zip(tracks, names, strict=True):
        before = len(t.timeline.segments)
        t.go_to(Step("locomotion", step.action, step.style, name, None, step.speed_factor, source=step.source,
                     span=step.span), name)
        walks.append(t.timeline.segments[-1] if len(t.timeline.segments) > before else None)
    arrive = max(t.frame for t in tracks)
    for i, (t, seg) in enumerate(zip(tracks, walks, strict=True)):
        if seg is not None and t.frame < arrive:  # waits where it stands, turned to the other(s)
            toward = froms[1 - i] if n == 2 else center
            t.insert_idle(seg, arrive - t.frame, facing_between(froms[i], toward))
        elif seg is None:
            t.idle_until(arrive, t.face(center))
        face = t.face(center)
        if face is not None:
            t.timeline.heading = face
    ties = []
    for i in range(1, n):
        ties.append(Tie("meet", tracks[0].name, tracks[i].name, walks[0], walks[i], place, arrive / tracks[0].fps,
                        step.source))
    return ties


def follow(track: Track, leader: Track, step: Step, bystanders: list[Track] | None = None) -> Tie:
    """Walk the leader's path from now on, FOLLOW_GAP_M behind along it: first to where the
    leader is now (routed around obstacles), then along their trail, never closer than the gap
    to the leader or to a bystander (waiting when they stop), until they stand still at their
    track's end."""
    fps = track.fps
    t0 = track.frame
    end = max(leader.frame, t0)
    trail = np.asarray([leader.position_at(f / fps) for f in range(t0, end + 1)])
    tie = Tie("follow", track.name, leader.name, None, source=step.source)
    connector = _route_to(track, trail[0], step)
    if connector is None:
        track.timeline.warnings.append(f"'{step.source}': {leader.name} cannot be reached; left out.")
        return tie
    path = np.concatenate([connector, trail[1:]]) if len(connector) else trail
    cum = arc_lengths(path)
    c = float(cum[len(connector) - 1]) if len(connector) else 0.0
    lead = c + np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(trail, axis=0).T))])  # leader's arc at each frame
    gait = step.action if step.action in ("walk", "run", "dash") else "walk"
    vmax = track.timeline.speeds.gait(gait, step.style).steady_mps * FOLLOW_CATCH_UP / fps
    goal = max(0.0, float(cum[-1]) - FOLLOW_GAP_M)
    f = [0.0]
    k = 0
    limit = (end - t0) + int(60 * fps)
    times = (t0 + np.arange(limit + 1)) / fps
    near = [b.positions_at(times) for b in bystanders or []] + [np.concatenate(
        [trail, np.repeat(trail[-1:], max(0, limit + 1 - len(trail)), axis=0)])[:limit + 1]]
    while k < limit:
        k += 1
        ahead = float(lead[min(k, len(lead) - 1)]) - FOLLOW_GAP_M
        nxt = max(f[-1], min(f[-1] + vmax, ahead, goal))
        for _ in range(8):  # and never nearer than the gap in a straight line (a connector's end)
            p = np.array([np.interp(nxt, cum, path[:, 0]), np.interp(nxt, cum, path[:, 1])])
            if nxt <= f[-1] or all(np.hypot(*(p - q[k])) >= FOLLOW_GAP_M for q in near):
                break
            nxt = f[-1] + (nxt - f[-1]) * 0.5
        else:
            nxt = f[-1]
        f.append(nxt)
        if k >= len(lead) - 1 and nxt >= goal - 1e-6:
            break
    while len(f) > 2 and f[-1] - f[-2] < 1e-9 and f[-2] - f[-3] < 1e-9:
        f.pop()  # standing at the end belongs to what comes next
    if f[-1] < 1e-6:
        tie.kind = "follow"
        track.timeline.warnings.append(f"'{step.source}': {leader.name} is already close; no walk needed.")
        return tie
    samples = np.stack([np.interp(f, cum, path[:, 0]), np.interp(f, cum, path[:, 1])], axis=1)
    from services.scheduler.domain.timeline import _facings

    facing = _facings(samples, track.timeline.heading, 0.0)
    nframes = len(samples) - 1
    t = track.timeline
    t._emit(step, "locomotion", gait, nframes, samples, facing, None, "path", f[-1] * fps / nframes)
    t.pos, t.node, t.place = samples[-1].copy(), None, None
    face = track.face(leader.position_at(t.frame / fps))
    t.heading = face if face is not None else float(facing[-1])
    tie.segment = t.segments[-1]
    tie.at_s = t0 / fps
    return tie


def _route_to(track: Track, point: np.ndarray, step: Step) -> np.ndarray | None:
    """The dense path from the character to `point` as the planner routes it; empty when there."""
    if float(np.hypot(*(point - track.pos))) < 0.05:
        return np.zeros((0, 2))
    name = track.place_at(point)
    t = track.timeline
    target = SceneGraph.location_node(t.names.index(name))
    g = t.graph
    if t.node is not None:
        route = g.smoothed_arc(t.node, target)
        return None if route is None else route[0]
    poly = t._polyline_to(target)
    dense = None if poly is None else smooth(g, poly)
    return dense


def face(track: Track, other: Track) -> None:
    """Turn the action just laid out toward `other` where they are at its start."""
    seg = track.timeline.segments[-1] if track.timeline.segments else None
    if seg is None or seg.kind != "action":
        return
    track.face_last(other.position_at(seg.start_s))


__all__ = ["FOLLOW_GAP_M", "MEET_GAP_M", "WALK_TO_GAP_M", "Tie", "face", "facing_between", "follow", "meet", "ring",
           "wait_for", "walk_to"]
