"""Foot locking: feet that the rules say are planted stay where they touched down.

Root corrections (a path follower pulling the root toward the plan, actions anchored at their
place) move the whole body, planted feet included. This pass runs after them and moves each
planted foot back with two-bone leg IK (motioncore.leg_ik), as game motion matching does
(orangeduck/Motion-Matching controller.cpp: contact lock, then IK).

Per foot and frame, from the uncorrected frames:
- contacts by the database build's rule (motioncore.contacts: low and slow), for the ankle
  and the toe;
- the foot is locked on the toe while the toe is in contact (the foot pivots about its ball
  at heel-off), else on the ankle while the heel is in contact, else free;
- a lock starts where the *corrected* joint is on that frame (continuing the offset the foot
  already had, so nothing jumps) and holds that ground position (x, z); heights stay the
  frame's own, so the foot keeps its height on the floor and its roll;
- the correction is a horizontal offset of the whole foot (IK moves the ankle, the foot keeps
  its world rotation, so the toe follows exactly); it is clamped to `max_offset_m`, and
  after a contact it blends out to zero over `blend_out_frames` from its value and its
  velocity (so the foot leaves the ground without a kick); a foot touching down settles over
  `settle_frames` from the velocity it had (a foot stopped dead in one frame, or let go at
  once, is a jerk spike through the leg).
Frames with no offset are returned bit for bit.

Lookahead: a contact on frame t needs the speed at t, a central difference with frame t+1, so
the streaming form (`FootLockStream`) holds back one frame, and works in batches of at least
BATCH_FRAMES final frames (a pass costs about the same for 1 frame as for 30, and the path
follower's picks arrive 5-10 frames at a time): it holds back at most MAX_HELD_FRAMES (0.5 s).
It yields the same frames as the batch form (`foot_lock`) for any chunking.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, replace

import numpy as np

from motioncore import CANONICAL_FPS
from motioncore.bodyparts import BodyParts
from motioncore.contacts import ANKLE_HEIGHT_THRESHOLD_M, TOE_HEIGHT_THRESHOLD_M, foot_contacts
from motioncore.leg_ik import leg_ik
from motioncore.skeleton import Skeleton, joint_positions
from proto.v1.frames import FrameChunk
from services.blender.domain.seams import quintic_hermite

FREE, ANKLE, TOE = 0, 1, 2  # what a foot is locked on
LOOKAHEAD_FRAMES = 1  # frames after a frame that its contact needs (the speed's central difference)
BATCH_FRAMES = 15  # the streaming form locks at least this many final frames at once ...
MAX_HELD_FRAMES = LOOKAHEAD_FRAMES + BATCH_FRAMES - 1  # ... so it holds back at most this many


@dataclass(frozen=True)
class FootLockConfig:
    blend_out_frames: int = 12  # frames over which a released lock's offset goes to zero
    release_curvature: float = 1.0  # share of the lock's last acceleration a released offset keeps
    settle_frames: int = 2  # frames over which a touching-down foot comes to rest (0: at once); tuned, README
    max_offset_m: float = 0.25  # a lock never pulls a foot further than this from the frame's own
    speed_threshold_mps: float = 0.6  # contact rule, as the database build (motioncore.contacts)
    soft_reach_m: float = 0.03  # the leg eases into its last 3 cm of reach (no knee snap; leg_ik)


@dataclass(frozen=True)
class Leg:
    hip: int  # thigh joint
    knee: int
    ankle: int
    toe: int


@dataclass(frozen=True)
class FootRig:
    """The skeleton and its two legs (left, right), found from the database's body parts."""

    skeleton: Skeleton
    legs: tuple[Leg, Leg]

    @staticmethod
    def from_body_parts(skeleton: Skeleton, parts: BodyParts) -> FootRig:
        legs = []
        for ankle, toe in ((parts.left_ankle, parts.left_toe), (parts.right_ankle, parts.right_toe)):
            knee = skeleton.parents[ankle]
            hip = skeleton.parents[knee] if knee >= 0 else -1
            if hip <= 0 or skeleton.parents[toe] != ankle:
                raise ValueError(
                    f"foot {skeleton.joint_names[ankle]} is not the end of a thigh -> knee -> ankle -> toe chain"
                )
            legs.append(Leg(hip, knee, ankle, toe))
        return FootRig(skeleton, (legs[0], legs[1]))

    @property
    def feet(self) -> list[int]:
        """(left ankle, left toe, right ankle, right toe), the order of db.contacts."""
        return [j for leg in self.legs for j in (leg.ankle, leg.toe)]


@dataclass(frozen=True)
class FootState:
    """Where one foot stands between frames (carried across streamed chunks)."""

    mode: int = FREE
    lock: tuple[float, float] = (0.0, 0.0)  # ground (x, z) of the locked joint, metres
    release: tuple[float, float] = (0.0, 0.0)  # offset when the last lock ended
    age: int = 0  # frames since the mode began (a lock: its first frame is 0; free: since the release)
    offset: tuple[float, float] = (0.0, 0.0)  # the last frame's offset
    velocity: tuple[float, float] = (0.0, 0.0)  # its change over the last frame (metres a frame)
    acceleration: tuple[float, float] = (0.0, 0.0)  # the change of that change (metres a frame^2)
    carry: tuple[float, float] = (0.0, 0.0)  # the velocity a mode began with (released offset / settling foot)
    pull: tuple[float, float] = (0.0, 0.0)  # the acceleration a released offset began with
    joints: tuple[float, float, float, float] | None = None  # the last frame's uncorrected ankle and toe (x, z)


def _ease_out(s: np.ndarray) -> np.ndarray:
    """(K,) in [0, 1] -> (K,): a value that starts with slope 1 and comes to rest at 1/2 at s = 1
    with zero slope and curvature (the integral of 1 - smoothstep): a velocity that fades out."""
    s = np.clip(s, 0.0, 1.0)
    return s - s**3 + 0.5 * s**4


def foot_offsets(
    ankle_xz: np.ndarray,
    toe_xz: np.ndarray,
    ankle_contact: np.ndarray,
    toe_contact: np.ndarray,
    state: FootState,
    config: FootLockConfig,
) -> tuple[np.ndarray, FootState]:
    """Horizontal offsets (T, 2) of one foot and its state after the frames.

    ankle_xz, toe_xz: (T, 2) ground positions (x, z) of the uncorrected joints, metres;
    ankle_contact, toe_contact: (T,) bool. Runs of one mode are done at once (a few per step).

    Both mode changes keep the corrected foot's motion (a velocity that jumps is a jerk spike
    through the leg): a released offset fades out from its value, velocity and (a share
    `release_curvature` of) its acceleration (quintic Hermite over `blend_out_frames`), and a
    foot that touches down (or shifts its lock from heel to toe) comes to rest over
    `settle_frames` from the velocity it had, its lock point half a step per settle frame
    ahead of where the contact began.
    """
    nframes = len(ankle_xz)
    out = np.zeros((nframes, 2))
    want = np.where(toe_contact, TOE, np.where(ankle_contact, ANKLE, FREE))
    edges = np.flatnonzero(np.diff(want)) + 1
    mode, lock, release, age, prev, carry = (
        state.mode,
        np.array(state.lock),
        np.array(state.release),
        state.age,
        np.array(state.offset),
        np.array(state.carry),
    )
    velocity, acceleration, pull = np.array(state.velocity), np.array(state.acceleration), np.array(state.pull)
    before_frames = np.stack([prev - velocity, prev])  # the offsets of the two frames before these
    last = None if state.joints is None else np.array(state.joints).reshape(2, 2)  # (ankle, toe) before frame 0
    for lo, hi in zip(np.r_[0, edges], np.r_[edges, nframes], strict=True):
        if lo == hi:
            continue
        run = int(want[lo])
        joint = toe_xz if run == TOE else ankle_xz
        if run != mode:
            if run == FREE:
                release, carry, pull = prev, velocity, acceleration * config.release_curvature
            else:
                before = joint[lo - 1] if lo > 0 else (None if last is None else last[1 if run == TOE else 0])
                if before is None or config.settle_frames <= 0:
                    lock, carry = joint[lo] + prev, np.zeros(2)  # where the corrected joint is now
                else:  # ... where it gets to with its offset still moving, and that step, to settle
                    lock, carry = joint[lo] + prev + velocity, joint[lo] - before + velocity
            mode, age = run, 0
        if mode == FREE:
            steps = age + np.arange(1, hi - lo + 1)
            n = max(config.blend_out_frames, 1)
            basis = quintic_hermite(steps / n)
            out[lo:hi] = (
                release[None] * basis[0][:, None]
                + (carry * n)[None] * basis[1][:, None]
                + (pull * n * n)[None] * basis[2][:, None]
            )
        else:
            off = lock[None] - joint[lo:hi]
            if config.settle_frames > 0:  # the settling, and after it the distance it went
                k = float(config.settle_frames)
                off = off + (carry * k)[None] * _ease_out((age + np.arange(hi - lo)) / k)[:, None]
            norm = np.linalg.norm(off, axis=-1, keepdims=True)
            out[lo:hi] = off * np.minimum(1.0, config.max_offset_m / np.maximum(norm, 1e-12))
        age += hi - lo
        history = np.concatenate([before_frames, out[max(0, hi - 3) : hi]])[-3:]  # the last three offsets
        velocity, acceleration = history[2] - history[1], history[2] - 2 * history[1] + history[0]
        prev = out[hi - 1]
    joints = state.joints if nframes == 0 else (*ankle_xz[-1].tolist(), *toe_xz[-1].tolist())
    pairs = [tuple(v.tolist()) for v in (lock, release, prev, velocity, acceleration, carry, pull)]
    new = FootState(mode, pairs[0], pairs[1], int(age), pairs[2], pairs[3], pairs[4], pairs[5], pairs[6], joints)
    return out, new


def _contacts(feet: np.ndarray, fps: float, config: FootLockConfig) -> np.ndarray:
    """(T, 4) bool contacts of foot joint positions (T, 4, 3), the database build's rule."""
    thresholds = np.array([ANKLE_HEIGHT_THRESHOLD_M, TOE_HEIGHT_THRESHOLD_M] * 2)
    return foot_contacts(feet, fps, thresholds, config.speed_threshold_mps)


def _lock(
    rig: FootRig,
    rotations: np.ndarray,
    root: np.ndarray,
    feet: np.ndarray,
    contacts: np.ndarray,
    states: tuple[FootState, FootState],
    config: FootLockConfig,
) -> tuple[np.ndarray, tuple[FootState, FootState]]:
    """Corrected rotations (T, J, 4) of frames with their feet (T, 4, 3) and contacts (T, 4)."""
    offsets = np.zeros((len(rotations), 2, 2))
    new_states = []
    for i, state in enumerate(states):
        offsets[:, i], s = foot_offsets(
            feet[:, 2 * i][:, [0, 2]],
            feet[:, 2 * i + 1][:, [0, 2]],
            contacts[:, 2 * i],
            contacts[:, 2 * i + 1],
            state,
            config,
        )
        new_states.append(s)
    moved = np.flatnonzero(np.any(offsets != 0.0, axis=(1, 2)))
    out = np.array(rotations, dtype=np.float64)
    if len(moved):
        ankles = feet[moved][:, [0, 2]]
        targets = ankles.copy()
        targets[..., 0] += offsets[moved, :, 0]
        targets[..., 2] += offsets[moved, :, 1]
        chains = [(leg.hip, leg.knee, leg.ankle) for leg in rig.legs]
        poles = feet[moved][:, [1, 3]] - ankles  # a straight knee bends toward the toes
        poles[..., 1] = 0.0
        out[moved] = leg_ik(
            rig.skeleton, out[moved], root[moved], chains, targets, poles, soft_reach_m=config.soft_reach_m
        )
    return out, (new_states[0], new_states[1])


def foot_lock(
    rig: FootRig,
    rotations: np.ndarray,
    root_positions: np.ndarray,
    fps: float = CANONICAL_FPS,
    config: FootLockConfig | None = None,
) -> np.ndarray:
    """Rotations (T, J, 4) with planted feet locked; root_positions (T, 3) stay as they are."""
    config = config or FootLockConfig()
    rotations = np.asarray(rotations, dtype=np.float64)
    root = np.asarray(root_positions, dtype=np.float64)
    if len(rotations) == 0:
        return rotations.copy()
    feet = joint_positions(rig.skeleton, rotations, root, rig.feet).reshape(len(rotations), 4, 3)
    out, _ = _lock(rig, rotations, root, feet, _contacts(feet, fps, config), (FootState(), FootState()), config)
    return out


def foot_lock_chunks(rig: FootRig, chunks: list[FrameChunk], config: FootLockConfig | None = None) -> list[FrameChunk]:
    """foot_lock over consecutive chunks taken together; the same chunks back, rotations locked."""
    if not chunks:
        return []
    fps = float(chunks[0].fps)
    rot = foot_lock(
        rig,
        np.concatenate([c.rotations for c in chunks]),
        np.concatenate([c.root_positions for c in chunks]),
        fps,
        config,
    ).astype(np.float32)
    bounds = np.cumsum([0] + [c.nframes for c in chunks])
    return [replace(c, rotations=rot[lo:hi]) for c, lo, hi in zip(chunks, bounds[:-1], bounds[1:], strict=True)]


class FootLockStream:
    """foot_lock over FrameChunks that arrive in order, holding back at most MAX_HELD_FRAMES.

    `push(chunk)` returns the chunks that are final now (pieces of the chunks pushed so far,
    never merged across chunks, every field sliced along); `finish()` returns the rest;
    `stream(chunks)` does both. Root positions, segment ids and synthesized marks are kept.
    """

    def __init__(self, rig: FootRig, config: FootLockConfig | None = None) -> None:
        self.rig = rig
        self.config = config or FootLockConfig()
        self._states = (FootState(), FootState())
        self._chunks: list[tuple[FrameChunk, int]] = []  # pending chunks, first frame not yet out
        self._rot = np.zeros((0, rig.skeleton.njoints, 4))
        self._root = np.zeros((0, 3))
        self._feet = np.zeros((0, 4, 3))
        self._before: np.ndarray | None = None  # feet (4, 3) of the last frame out, for its speed
        self._fps: float | None = None

    def copy(self) -> FootLockStream:
        """An independent copy of the stream's state (its arrays are replaced, never written into)."""
        other = copy.copy(self)
        other._chunks = list(self._chunks)
        return other

    def push(self, chunk: FrameChunk) -> list[FrameChunk]:
        if chunk.nframes == 0:
            return []
        if self._fps is not None and chunk.fps != self._fps:
            raise ValueError(f"chunk at {chunk.fps} fps after chunks at {self._fps} fps")
        self._fps = float(chunk.fps)
        self._chunks.append((chunk, 0))
        self._rot = np.concatenate([self._rot, np.asarray(chunk.rotations, dtype=np.float64)])
        self._root = np.concatenate([self._root, np.asarray(chunk.root_positions, dtype=np.float64)])
        final = len(self._rot) - LOOKAHEAD_FRAMES
        return self._emit(final) if final >= BATCH_FRAMES else []

    def finish(self) -> list[FrameChunk]:
        return self._emit(len(self._rot))

    def stream(self, chunks: Iterable[FrameChunk]) -> Iterator[FrameChunk]:
        source = iter(chunks)
        try:
            for chunk in source:
                yield from self.push(chunk)
            yield from self.finish()
        finally:  # a consumer that stops early stops the producer too
            close = getattr(source, "close", None)
            if close is not None:
                close()

    def _emit(self, nfinal: int) -> list[FrameChunk]:
        if nfinal <= 0:
            return []
        if len(self._feet) < len(self._rot):  # FK of the frames pushed since the last pass, at once
            new = slice(len(self._feet), None)
            feet = joint_positions(self.rig.skeleton, self._rot[new], self._root[new], self.rig.feet)
            self._feet = np.concatenate([self._feet, feet.reshape(-1, 4, 3)])
        window = self._feet if self._before is None else np.concatenate([self._before[None], self._feet])
        skip = 0 if self._before is None else 1
        assert self._fps is not None
        contacts = _contacts(window, self._fps, self.config)[skip : skip + nfinal]
        rot, self._states = _lock(
            self.rig, self._rot[:nfinal], self._root[:nfinal], self._feet[:nfinal], contacts, self._states, self.config
        )
        self._before = self._feet[nfinal - 1]
        self._rot, self._root, self._feet = self._rot[nfinal:], self._root[nfinal:], self._feet[nfinal:]
        out, used = [], 0
        while used < nfinal:
            chunk, lo = self._chunks[0]
            take = min(chunk.nframes - lo, nfinal - used)
            hi = lo + take
            out.append(
                replace(
                    chunk,
                    start_frame=chunk.start_frame + lo,
                    root_positions=np.asarray(chunk.root_positions[lo:hi]),
                    rotations=rot[used : used + take].astype(np.float32),
                    segment_ids=np.asarray(chunk.segment_ids[lo:hi]),
                    synthesized=None if chunk.synthesized is None else np.asarray(chunk.synthesized[lo:hi]),
                )
            )
            used += take
            if hi == chunk.nframes:
                self._chunks.pop(0)
            else:
                self._chunks[0] = (chunk, hi)
        return out
