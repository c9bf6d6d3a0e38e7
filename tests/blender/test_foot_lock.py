"""Foot locking: planted feet stay put under root drift; the stream equals the batch pass."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motioncore.bodyparts import BodyParts
from motioncore.contacts import ANKLE_HEIGHT_THRESHOLD_M, TOE_HEIGHT_THRESHOLD_M, foot_contacts
from motioncore.rotations import axis_angle_to_quat, quat_angle_between
from motioncore.skeleton import joint_positions
from proto.v1.blend import BlendSegment
from proto.v1.common import ClipRef
from proto.v1.frames import FrameChunk
from services.blender.domain import Blender
from services.blender.domain.foot_lock import (
    BATCH_FRAMES,
    LOOKAHEAD_FRAMES,
    MAX_HELD_FRAMES,
    FootLockConfig,
    FootLockStream,
    FootRig,
    FootState,
    foot_lock,
    foot_lock_chunks,
    foot_offsets,
)
from tests.motioncore.test_leg_ik import SKELETON

PARTS = BodyParts(3, 4, 7, 8, 1, 5, 0, 0, ())
RIG = FootRig.from_body_parts(SKELETON, PARTS)
FPS = 30.0
CONFIG = FootLockConfig()


def standing(nframes: int, drift_m: float = 0.1, period_s: float = 2.0, step: tuple[int, int] | None = None):
    """(rotations (T, 9, 4), root (T, 3)): knees bent 20 degrees, feet flat on the floor, the
    root swaying sideways by drift_m * sin(2 pi t / period); `step` lifts the left foot over
    the frames [a, b) (the thigh swings forward and the knee bends)."""
    t = np.arange(nframes) / FPS
    aa = np.zeros((nframes, 9, 3))
    for hip, knee, ankle in ((1, 2, 3), (5, 6, 7)):
        aa[:, hip, 0], aa[:, knee, 0], aa[:, ankle, 0] = np.radians(10), np.radians(-20), np.radians(10)
    if step is not None:
        a, b = step
        lift = np.zeros(nframes)
        lift[a:b] = np.sin(np.pi * (np.arange(b - a) + 0.5) / (b - a))
        aa[:, 1, 0] += np.radians(35) * lift
        aa[:, 2, 0] -= np.radians(60) * lift
    rot = axis_angle_to_quat(aa)
    rest_ankle = joint_positions(SKELETON, rot[:1], np.zeros((1, 3)), [3])[0, 0, 1]
    root = np.zeros((nframes, 3))
    root[:, 1] = 0.1 - rest_ankle  # ankles 0.1 m above the floor, toes 0.05
    root[:, 0] = drift_m * np.sin(2 * np.pi * t / period_s)
    return rot, root


def feet_of(rot, root):
    return joint_positions(SKELETON, rot, root, RIG.feet)  # (T, 4, 3)


def contacts_of(feet):
    return foot_contacts(feet, FPS, np.array([ANKLE_HEIGHT_THRESHOLD_M, TOE_HEIGHT_THRESHOLD_M] * 2))


def test_planted_feet_stay_put_while_the_root_sways():
    rot, root = standing(90, drift_m=0.1)
    before = feet_of(rot, root)
    assert contacts_of(before).all()  # sway of 0.31 m/s at most: every foot joint is planted
    exact = foot_lock(RIG, rot, root, FPS, FootLockConfig(soft_reach_m=0.0))
    ground = feet_of(exact, root)[..., [0, 2]]
    assert np.abs(ground - ground[:1]).max() < 1e-6  # every foot joint where it touched down
    out = foot_lock(RIG, rot, root, FPS)  # the default eases the last 3 cm of the legs' reach
    after = feet_of(out, root)
    assert np.abs(after[..., [0, 2]] - ground[:1]).max() < 1e-3
    np.testing.assert_allclose(feet_of(exact, root)[..., 1], before[..., 1], atol=1e-9)  # heights kept
    np.testing.assert_allclose(after[..., 1], before[..., 1], atol=2e-3)  # (a straight leg falls short: up)
    assert np.ptp(before[..., 0], axis=0).min() > 0.15  # (they did slide before)
    # The knees bend and straighten to absorb the sway, nothing jumps.
    assert np.degrees(quat_angle_between(out[1:], out[:-1])).max() < 5.0


def test_a_lifted_foot_is_released_and_blends_back_to_its_own_path():
    rot, root = standing(120, drift_m=0.1, step=(40, 60))
    before = feet_of(rot, root)
    contacts = contacts_of(before)
    assert not contacts[45:55, 0].any() and contacts[:35, 0].all()  # the left foot lifts
    out = foot_lock(RIG, rot, root, FPS)
    after = feet_of(out, root)
    # Released: the offset fades out, gone `blend_out_frames` after the last contact frame.
    last = int(np.flatnonzero(contacts[:60, 0] | contacts[:60, 1])[-1])
    free_from = last + 1 + CONFIG.blend_out_frames
    first_again = int(np.flatnonzero((contacts[:, 0] | contacts[:, 1]) & (np.arange(120) > 45))[0])
    if free_from < first_again:
        np.testing.assert_array_equal(out[free_from:first_again, 1:4], rot[free_from:first_again, 1:4])
    # The right foot never lifts and never moves; the left foot's correction has no jump.
    assert np.abs(after[:, 2:, [0, 2]] - after[:1, 2:, [0, 2]]).max() < 1e-3
    step = np.linalg.norm(np.diff(after[:, :2] - before[:, :2], axis=0), axis=-1)
    assert step.max() < 0.02  # offset changes by < 2 cm a frame (the sway moves 1 cm a frame)


def test_offsets_start_at_zero_follow_the_lock_and_fade_out():
    n = 40
    toe = np.stack([np.linspace(0.0, 0.39, n), np.zeros(n)], -1)  # sliding 0.3 m/s
    ankle = toe - np.array([0.1, 0.0])
    toe_contact = np.arange(n) < 20
    out, state = foot_offsets(ankle, toe, toe_contact, toe_contact, FootState(), CONFIG)
    np.testing.assert_allclose(toe[:20] + out[:20], toe[:1].repeat(20, 0), atol=1e-12)  # locked at touchdown
    assert out[0].tolist() == [0.0, 0.0]
    assert np.all(out[20 + CONFIG.blend_out_frames - 1 :] == 0.0) and state.mode == 0
    # Released, the foot sets off from rest (its offset keeps the lock's velocity) and catches
    # up with the clip smoothly: the third difference of its path stays below that of a fade
    # that starts flat (1 - smoothstep, which moves it by most of a clip's step at once).
    path = (toe + out)[:, 0]
    k = np.arange(1, CONFIG.blend_out_frames + 1) / CONFIG.blend_out_frames
    flat = out[:20, 0].tolist() + (out[19, 0] * (1 - k * k * (3 - 2 * k))).tolist()
    flat_path = toe[:, 0] + np.r_[flat, np.zeros(n - len(flat))]
    assert path[20] - path[19] < 0.2 * (flat_path[20] - flat_path[19])
    window = slice(16, 20 + CONFIG.blend_out_frames + 2)
    assert np.abs(np.diff(path[window], 3)).max() < 0.5 * np.abs(np.diff(flat_path[window], 3)).max()


def test_a_foot_that_touches_down_settles_instead_of_stopping_dead():
    n = 30
    toe = np.stack([np.linspace(0.0, 0.29, n), np.zeros(n)], -1)  # 1 cm a frame
    contact = np.arange(n) >= 10
    out, _ = foot_offsets(toe, toe, contact, contact, FootState(), CONFIG)
    corrected = (toe + out)[:, 0]
    steps = np.diff(corrected)
    assert np.all(steps[:9] == pytest.approx(0.01))  # free: the clip's own motion
    # the step fades over settle_frames instead of dropping from 1 cm to 0 in one frame
    assert np.abs(np.diff(steps)).max() < 0.0075
    assert np.all(steps[10 + CONFIG.settle_frames :] == pytest.approx(0.0, abs=1e-12))  # then it holds
    # locked half a step per settle frame past where the contact began
    assert corrected[-1] - toe[10, 0] == pytest.approx(0.01 * CONFIG.settle_frames / 2, abs=1e-9)
    stopped, _ = foot_offsets(toe, toe, contact, contact, FootState(), replace(CONFIG, settle_frames=0))
    assert np.abs(np.diff(np.diff((toe + stopped)[:, 0]))).max() == pytest.approx(0.01)  # (without: a dead stop)


def test_an_offset_is_clamped_to_the_maximum():
    n = 60
    toe = np.stack([np.linspace(0.0, 1.0, n), np.zeros(n)], -1)
    out, _ = foot_offsets(toe, toe, np.ones(n, bool), np.ones(n, bool), FootState(), CONFIG)
    assert np.linalg.norm(out, axis=-1).max() == pytest.approx(CONFIG.max_offset_m)


def test_state_carries_across_split_frames():
    rng = np.random.default_rng(0)
    n = 200
    toe = np.cumsum(rng.normal(0, 0.01, (n, 2)), axis=0)
    ankle = toe + rng.normal(0, 0.002, (n, 2))
    ca, ct = rng.random(n) < 0.6, rng.random(n) < 0.5
    whole, _ = foot_offsets(ankle, toe, ca, ct, FootState(), CONFIG)
    parts, state = [], FootState()
    for lo, hi in ((0, 7), (7, 8), (8, 90), (90, 200)):
        o, state = foot_offsets(ankle[lo:hi], toe[lo:hi], ca[lo:hi], ct[lo:hi], state, CONFIG)
        parts.append(o)
    np.testing.assert_array_equal(np.concatenate(parts), whole)


def _chunks(rot, root, cuts):
    bounds = [0, *cuts, len(rot)]
    synthesized = np.arange(len(rot)) % 7 == 0
    return [
        FrameChunk(
            start_frame=lo,
            fps=FPS,
            root_positions=root[lo:hi].astype(np.float32),
            rotations=rot[lo:hi].astype(np.float32),
            segment_ids=np.full(hi - lo, i, np.int32),
            synthesized=synthesized[lo:hi] if i % 2 else None,
        )
        for i, (lo, hi) in enumerate(zip(bounds[:-1], bounds[1:], strict=True))
        if hi > lo
    ]


@settings(max_examples=20, derandomize=True, deadline=None)
@given(
    st.one_of(
        st.lists(st.integers(1, 149), max_size=8, unique=True).map(sorted),
        st.integers(1, 7).map(lambda k: list(range(k, 150, k))),  # the path follower's short picks
    )
)
def test_the_stream_equals_the_batch_for_any_chunking(cuts):
    rot, root = standing(150, drift_m=0.12, step=(40, 62))
    chunks = _chunks(rot, root, cuts)
    batch = foot_lock_chunks(RIG, chunks)
    locker = FootLockStream(RIG)
    streamed, pushed = [], 0
    for chunk in chunks:
        streamed += locker.push(chunk)
        pushed += chunk.nframes
        held = pushed - sum(c.nframes for c in streamed)
        assert LOOKAHEAD_FRAMES <= held <= MAX_HELD_FRAMES
        assert held - LOOKAHEAD_FRAMES < BATCH_FRAMES  # whatever can go in a batch has gone
    streamed += locker.finish()
    assert [c.start_frame for c in streamed] == list(np.cumsum([0] + [c.nframes for c in streamed[:-1]]))
    for name in ("rotations", "root_positions", "segment_ids"):
        np.testing.assert_array_equal(
            np.concatenate([getattr(c, name) for c in streamed]), np.concatenate([getattr(c, name) for c in batch])
        )
    # Fields kept: each piece comes from one input chunk, its ids and marks sliced along.
    marks = [c.synthesized for c in streamed]
    assert all(m is None or m.dtype == bool for m in marks)
    origin = {c.segment_ids[0]: c for c in chunks}
    for piece in streamed:
        src = origin[piece.segment_ids[0]]
        assert (piece.synthesized is None) == (src.synthesized is None)
        lo = piece.start_frame - src.start_frame
        if src.synthesized is not None:
            np.testing.assert_array_equal(piece.synthesized, src.synthesized[lo : lo + piece.nframes])
        np.testing.assert_array_equal(piece.root_positions, src.root_positions[lo : lo + piece.nframes])
    moved = np.concatenate([c.rotations for c in batch]) - np.concatenate([c.rotations for c in chunks])
    assert np.abs(moved).max() > 1e-3  # it did lock something


def test_the_stream_closes_its_source_when_the_consumer_stops():
    rot, root = standing(60)
    closed = []

    def source():
        try:
            yield from _chunks(rot, root, [20, 40])
        finally:
            closed.append(True)

    stream = FootLockStream(RIG).stream(source())
    next(stream)
    stream.close()
    assert closed == [True]


def _segments(db, lengths=(40, 25, 60)):
    return [
        BlendSegment(clip=ClipRef(db_version=db.version, clip_id=i % db.nclips, start=3, stop=3 + n), segment_index=i)
        for i, n in enumerate(lengths)
    ]


def test_the_blender_locks_its_output_when_the_setting_is_on(synth_db, settings):
    off = Blender(synth_db, None, settings.model_copy(update={"blender_foot_lock": False}))
    on = Blender(synth_db, None, settings)
    assert on.foot_lock and not off.foot_lock
    segs = _segments(synth_db)
    raw = off.blend_refs(segs, "inertialization", 10)
    locked = on.blend_refs(segs, "inertialization", 10)
    expected = foot_lock_chunks(on.foot_rig, raw)
    assert [c.nframes for c in locked] == [c.nframes for c in raw]
    for a, b in zip(locked, expected, strict=True):
        np.testing.assert_array_equal(a.rotations, b.rotations)
        np.testing.assert_array_equal(a.root_positions, b.root_positions)
    streamed = list(on.blend_stream(segs, "inertialization", 10))
    np.testing.assert_allclose(
        np.concatenate([c.rotations for c in streamed]), np.concatenate([c.rotations for c in locked]), atol=1e-6
    )
    raw_streamed = list(off.blend_stream(segs, "inertialization", 10))
    assert streamed[0].nframes == raw_streamed[0].nframes - LOOKAHEAD_FRAMES  # the first frame barely waits
