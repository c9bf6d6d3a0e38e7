"""The checks of the language benchmark (`storymotion eval language`): one prompt's
expectations against the Plan (proto/v1/plan.py) the scheduler made of it, or the error it
raised. Pure functions of the plan; no scheduler import, so a test can feed any plan.

What a check reads (exactly; the parser is free in everything else):

  segments      the plan's segments in time order; each expected segment matcher must match
                a segment, in the same order (other segments may lie between; `only: true`
                demands exactly the listed segments). A matcher's keys, all optional:
                  kind      'locomotion' | 'action'
                  action    a list of acceptable `Segment.action` names, or a regex on it
                  text      a regex (case-insensitive, search) on `Segment.text`
                  stand     true: a segment that holds still: its path travels < 0.2 m and its
                            action names standing (STAND_ACTION regex), e.g. 'stand', 'idle'
                  location  the `Segment.location` (canonical scene name)
                  duration  [lo, hi] seconds of end_s - start_s
                  mentions  a regex found in the segment's fields other than `source`, `path`
                            and `facing` (its JSON): a layered segment ("waves while walking")
                            names the upper-body action there, in whatever field it has
  displacement  net displacement in the START's frame: d = last segment's path[-1] -
                plan.start_position, forward = d . (sin f, cos f), left = d . (sin(f+90),
                cos(f+90)) with f = plan.start_facing (facing 0 = +Z, 90 = +X: facing +Z the
                character's left is +X). Keys: forward / left (metres, +- tol, default
                0.3 m), forward_min / forward_max / left_min / left_max (bounds).
  travel        total ground path length of every segment (sum of |path[k+1] - path[k]|);
                `no_travel: true` demands < 0.2 m; `travel: {min, max}` bounds it.
  speed         travel speed of the locomotion segments that travel (>= 0.2 m): their total
                path length / their total duration (end_s - start_s). Keys: mps (+- rel,
                default 15 %), min, max; `gait` (a list) checks each such segment's gait.
  repetitions   {action: [names] or regex, count | min}: the number of segments whose action
                matches, each counting `Segment.repetitions` times when the plan's segments
                carry such an integer field (>= 1), else once. So a parser may give a
                repetition a segment of its own or one segment with a count: both count.
  turn          final facing change: last segment's facing[-1] - plan.start_facing, wrapped to
                (-180, 180], + = to the left. {deg, tol (default 20)}; deg 180 also accepts -180.
  winding       how far the path's direction of travel turns, summed over the locomotion
                segments' path steps (> 1 mm), degrees, + = to the left (counter-clockwise seen
                from above, +Y), - = to the right (clockwise). {dir: 'cw' | 'ccw' | 'any',
                min_deg (default 300)}: "walks in a circle clockwise" turns <= -300 degrees
                (a full circle of plan samples turns 355-360; an out-and-back loop 180-270).
  duration      [lo, hi]: the plan's duration_s.
  missing       regexes (case-insensitive, search): each must be found in plan.warnings
                (joined), or in the error's message when the prompt expects one.
  allowed_actions  no substitution: every segment's action is in this list or is a standing
                segment (as `stand` above).
  message       regexes (case-insensitive, search) the error's message must contain (a bad
                number's 422 names its limit).
  error         true: the scheduler must refuse (an error; `error_field` its field, default
                'story'); 'either': an error naming every `missing`, or a plan passing the
                other checks; absent/false: a plan is expected.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from proto.v1.plan import Plan, Segment

NO_TRAVEL_M = 0.2  # a standing segment, or a plan that must not travel, moves less than this
STAND_ACTION = re.compile(r"stand|idle|wait|still|rest|hold|pause|pose", re.IGNORECASE)
DEFAULT_DISPLACEMENT_TOL_M = 0.3
DEFAULT_SPEED_REL_TOL = 0.15
DEFAULT_TURN_TOL_DEG = 20.0
DEFAULT_WINDING_DEG = 300.0
# the segment fields a `mentions` matcher ignores: the clause it came from says what was asked,
# not what is played, and the path samples are numbers
_NOT_MENTIONS = {"source", "path", "facing"}


EXPECT_KEYS = frozenset({
    "segments", "only", "displacement", "no_travel", "travel", "speed", "repetitions", "turn", "duration",
    "missing", "allowed_actions", "error", "error_field", "winding", "message",
})
MATCHER_KEYS = frozenset({"kind", "action", "text", "stand", "location", "duration", "mentions"})
_SUB_KEYS = {
    "displacement": {"forward", "left", "tol", "forward_min", "forward_max", "left_min", "left_max"},
    "speed": {"mps", "rel", "min", "max", "gait"}, "turn": {"deg", "tol"},
    "repetitions": {"action", "count", "min"}, "travel": {"min", "max"}, "winding": {"dir", "min_deg"},
}


def unknown_keys(expect: Mapping[str, Any]) -> list[str]:
    """Keys of an expectation (and of its segment matchers) that no check reads: a typo there
    would pass silently, so the loader refuses them."""
    bad = sorted(set(expect) - EXPECT_KEYS)
    for key, allowed in _SUB_KEYS.items():
        bad += sorted(f"{key}.{k}" for k in set(expect.get(key) or {}) - allowed)
    for m in expect.get("segments") or []:
        bad += sorted(f"segments.{k}" for k in set(m) - MATCHER_KEYS)
    return bad


@dataclass(frozen=True)
class Refusal:
    """The scheduler's error for a prompt: its machine type, field and message; `fallback`: why
    the LLM backend gave no plan, when the refusal is the embedded parser's after it."""

    type: str
    field: str | None
    message: str
    fallback: str | None = None


# ------------------------------------------------------------------------------------------
# Metrics: small pure functions of the plan
# ------------------------------------------------------------------------------------------


def heading(deg: float) -> np.ndarray:
    """(2,) unit ground vector (x, z) of a facing in degrees (0 = +Z, 90 = +X)."""
    r = math.radians(deg)
    return np.array([math.sin(r), math.cos(r)])


def path_length(path: list[list[float]]) -> float:
    """Ground length of a (N, 2) path, metres; 0 for one sample."""
    p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0


def net_displacement(plan: Plan) -> tuple[float, float]:
    """(forward, left) metres from the start to the last segment's path end, in the start's frame."""
    end = np.asarray(plan.segments[-1].path[-1], dtype=np.float64)
    d = end - np.asarray(plan.start_position, dtype=np.float64)
    return float(d @ heading(plan.start_facing)), float(d @ heading(plan.start_facing + 90.0))


def total_travel(plan: Plan) -> float:
    """Ground path length of every segment together, metres."""
    return sum(path_length(s.path) for s in plan.segments)


def facing_change(plan: Plan) -> float:
    """Last facing minus the start facing, degrees wrapped to (-180, 180]; + = turned left."""
    d = (plan.segments[-1].facing[-1] - plan.start_facing) % 360.0
    return d - 360.0 if d > 180.0 else d


def path_winding(plan: Plan) -> float:
    """Total turn of the direction of travel along the locomotion paths, degrees; + = left
    (the facing convention: bearing atan2(dx, dz), 0 = +Z, 90 = +X)."""
    total = 0.0
    for s in plan.segments:
        if s.kind != "locomotion":
            continue
        p = np.asarray(s.path, dtype=np.float64).reshape(-1, 2)
        step = np.diff(p, axis=0)
        step = step[np.linalg.norm(step, axis=1) > 1e-3]
        if len(step) < 2:
            continue
        bearing = np.degrees(np.arctan2(step[:, 0], step[:, 1]))
        total += float((((np.diff(bearing) + 180.0) % 360.0) - 180.0).sum())
    return total


def travel_speed(plan: Plan) -> tuple[float | None, list[Segment]]:
    """(total length / total duration of the travelling locomotion segments, those segments);
    (None, []) when none travels."""
    moving = [s for s in plan.segments if s.kind == "locomotion" and path_length(s.path) >= NO_TRAVEL_M]
    seconds = sum(s.end_s - s.start_s for s in moving)
    if not moving or seconds <= 0:
        return None, []
    return sum(path_length(s.path) for s in moving) / seconds, moving


def repetitions_of(segment: Segment) -> int:
    """How many repetitions one segment holds: its integer `repetitions` field if the plan
    carries one (>= 1), else 1."""
    n = getattr(segment, "repetitions", None)
    return n if isinstance(n, int) and not isinstance(n, bool) and n >= 1 else 1


def is_standing(segment: Segment) -> bool:
    return path_length(segment.path) < NO_TRAVEL_M and bool(STAND_ACTION.search(segment.action))


# ------------------------------------------------------------------------------------------
# Matchers and the check
# ------------------------------------------------------------------------------------------


def action_ok(want: str | list[str], action: str) -> bool:
    """Whether `action` is one of the names `want` lists, or matches `want` as a regex."""
    if isinstance(want, str):
        return re.search(want, action, re.IGNORECASE) is not None
    return action in set(want)


def segment_matches(m: Mapping[str, Any], s: Segment) -> bool:
    """Whether segment `s` satisfies matcher `m` (see the module docstring)."""
    if "kind" in m and s.kind != m["kind"]:
        return False
    if "action" in m and not action_ok(m["action"], s.action):
        return False
    if "text" in m and not re.search(m["text"], s.text, re.IGNORECASE):
        return False
    if m.get("stand") and not is_standing(s):
        return False
    if "location" in m and s.location != m["location"]:
        return False
    if "duration" in m:
        lo, hi = m["duration"]
        if not lo <= s.end_s - s.start_s <= hi:
            return False
    if "mentions" in m:
        fields = s.model_dump(exclude=_NOT_MENTIONS)
        if not re.search(m["mentions"], str(fields), re.IGNORECASE):
            return False
    return True


def describe(s: Segment) -> str:
    return f"{s.kind}:{s.action}" + (f"@{s.location}" if s.location else "") + f"/{s.end_s - s.start_s:.1f}s"


def _check_segments(expect: Mapping[str, Any], plan: Plan) -> list[str]:
    wanted = expect.get("segments") or []
    segs = plan.segments
    got = ", ".join(describe(s) for s in segs)
    if expect.get("only"):
        if len(segs) != len(wanted) or not all(segment_matches(m, s) for m, s in zip(wanted, segs, strict=False)):
            return [f"segments: want exactly {wanted}, got [{got}]"]
        return []
    k = 0
    for m in wanted:
        while k < len(segs) and not segment_matches(m, segs[k]):
            k += 1
        if k == len(segs):
            return [f"segments: no segment {m} in order in [{got}]"]
        k += 1
    return []


def _within(name: str, value: float, spec: Mapping[str, Any], key: str, tol: float, unit: str) -> list[str]:
    out = []
    if key in spec and abs(value - spec[key]) > tol:
        out.append(f"{name} {value:.2f} {unit}, want {spec[key]} +- {tol:g}")
    if f"{key}_min" in spec and value < spec[f"{key}_min"]:
        out.append(f"{name} {value:.2f} {unit}, want >= {spec[f'{key}_min']}")
    if f"{key}_max" in spec and value > spec[f"{key}_max"]:
        out.append(f"{name} {value:.2f} {unit}, want <= {spec[f'{key}_max']}")
    return out


def _check_motion(expect: Mapping[str, Any], plan: Plan) -> list[str]:
    why: list[str] = []
    if "displacement" in expect:
        spec = expect["displacement"]
        tol = float(spec.get("tol", DEFAULT_DISPLACEMENT_TOL_M))
        fwd, left = net_displacement(plan)
        why += _within("forward", fwd, spec, "forward", tol, "m")
        why += _within("left", left, spec, "left", tol, "m")
    travel = total_travel(plan)
    if expect.get("no_travel") and travel >= NO_TRAVEL_M:
        why.append(f"travel {travel:.2f} m, want < {NO_TRAVEL_M} m (no travel)")
    if "travel" in expect:
        why += _within("travel", travel, {"t_" + k: v for k, v in expect["travel"].items()}, "t", 0.0, "m")
    if "speed" in expect:
        spec = expect["speed"]
        speed, moving = travel_speed(plan)
        if speed is None:
            why.append("speed: no locomotion segment travels")
        else:
            if "mps" in spec:
                rel = float(spec.get("rel", DEFAULT_SPEED_REL_TOL))
                if abs(speed - spec["mps"]) > rel * spec["mps"]:
                    why.append(f"speed {speed:.2f} m/s, want {spec['mps']} +- {rel:.0%}")
            if "min" in spec and speed < spec["min"]:
                why.append(f"speed {speed:.2f} m/s, want >= {spec['min']}")
            if "max" in spec and speed > spec["max"]:
                why.append(f"speed {speed:.2f} m/s, want <= {spec['max']}")
            if "gait" in spec and any(s.gait not in spec["gait"] for s in moving):
                why.append(f"gait {[s.gait for s in moving]}, want one of {spec['gait']}")
    if "turn" in expect:
        spec = expect["turn"]
        tol = float(spec.get("tol", DEFAULT_TURN_TOL_DEG))
        turned = facing_change(plan)
        off = abs((turned - spec["deg"] + 180.0) % 360.0 - 180.0)
        if off > tol:
            why.append(f"turn {turned:.0f} deg, want {spec['deg']} +- {tol:g}")
    if "winding" in expect:
        spec = expect["winding"]
        turned, least, way = path_winding(plan), float(spec.get("min_deg", DEFAULT_WINDING_DEG)), spec.get("dir", "any")
        ok = {"cw": turned <= -least, "ccw": turned >= least}.get(way, abs(turned) >= least)
        if not ok:
            why.append(f"path winds {turned:.0f} deg, want {way} by >= {least:g}")
    if "duration" in expect:
        lo, hi = expect["duration"]
        if not lo <= plan.duration_s <= hi:
            why.append(f"duration {plan.duration_s:.1f} s, want [{lo}, {hi}]")
    return why


def _check_counts(expect: Mapping[str, Any], plan: Plan) -> list[str]:
    why = []
    if "repetitions" in expect:
        spec = expect["repetitions"]
        n = sum(repetitions_of(s) for s in plan.segments if action_ok(spec["action"], s.action))
        if "count" in spec and n != spec["count"]:
            why.append(f"repetitions of {spec['action']}: {n}, want {spec['count']}")
        if "min" in spec and n < spec["min"]:
            why.append(f"repetitions of {spec['action']}: {n}, want >= {spec['min']}")
    if "allowed_actions" in expect:
        allowed = set(expect["allowed_actions"])
        bad = [s.action for s in plan.segments if s.action not in allowed and not is_standing(s)]
        if bad:
            why.append(f"substituted: {bad} not among {sorted(allowed)} (nor standing)")
    return why


def _missing_not_named(expect: Mapping[str, Any], text: str) -> list[str]:
    return [f"missing motion /{rx}/ not named" for rx in expect.get("missing") or []
            if not re.search(rx, text, re.IGNORECASE)]


def check(expect: Mapping[str, Any], outcome: Plan | Refusal) -> list[str]:
    """Why the outcome fails the expectations (empty: right). See the module docstring."""
    error = expect.get("error", False)
    if isinstance(outcome, Refusal):
        if not error:
            return [f"refused ({outcome.type}, {outcome.field}): {outcome.message}"]
        why = _missing_not_named(expect, outcome.message)
        why += [f"error message does not say /{rx}/: {outcome.message}" for rx in expect.get("message") or []
                if not re.search(rx, outcome.message, re.IGNORECASE)]
        want_field = expect.get("error_field", "story")
        if outcome.field != want_field:
            why.append(f"error field {outcome.field!r}, want {want_field!r}")
        return why
    if error is True:
        got = ", ".join(describe(s) for s in outcome.segments)
        return [f"planned [{got}], want a refusal"]
    if not outcome.segments:
        return ["empty plan"]
    return (_check_segments(expect, outcome) + _check_motion(expect, outcome) + _check_counts(expect, outcome)
            + _missing_not_named(expect, " | ".join(outcome.warnings)))


__all__ = [
    "EXPECT_KEYS",
    "NO_TRAVEL_M",
    "Refusal",
    "action_ok",
    "check",
    "facing_change",
    "heading",
    "is_standing",
    "net_displacement",
    "path_length",
    "path_winding",
    "repetitions_of",
    "segment_matches",
    "total_travel",
    "travel_speed",
    "unknown_keys",
]
