"""How a transition between two clips is laid out, and generating transitions by any method.

Layout of the junction between clip A (before) and clip B (after) for a requested length n:
the last floor(n / 2) frames of A (A's "tail") and the first ceil(n / 2) frames of B (B's
"head") are replaced by n generated frames, so the output keeps exactly the frame count (and
so the timing) of the plan. The generator sees the CONTEXT_FRAMES final frames before A's
tail (already blended, so chained transitions stay continuous) and the TARGET_FRAMES original
frames of B right after its head (the seam correction also the one after those, when B keeps
it out of its own tail: `Window.after_rot`):

    A: ... [context C][tail]      B: [head][target G] ...
                      \\____ n generated ____/

Short clips: every clip keeps at least TARGET_FRAMES original frames after its head, and a
clip's head plus tail never exceed its length minus that; the head is served first. A tail is
decided from A alone (before B is known), so A's frames up to its tail can be emitted at once.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from motioncore.contacts import ANKLE_HEIGHT_THRESHOLD_M, TOE_HEIGHT_THRESHOLD_M, foot_contacts
from motioncore.skeleton import Skeleton, joint_positions
from proto.v1.errors import Conflict, NotFound, StageError, UnknownBlendMethod
from services.blender.domain.model_config import TransitionNetwork
from services.blender.domain.representation import CONTEXT_FRAMES, TARGET_FRAMES
from services.blender.domain.seams import correct_seams
from services.blender.domain.smoothing import smooth_transition
from services.blender.domain.transition_methods import get_method, method_names
from services.blender.domain.windows import Window, decode_windows, encode_windows, indices_by_key


class BlendError(StageError, ValueError):
    """Bad blend input (frames, clip references, transition length): BlendError(message, field),
    422 validation_error; the subclasses below are the other kinds (proto.v1.errors) it meets."""


# The kind first: its status and type are the class's.
class UnknownClip(NotFound, BlendError):
    """A clip reference names a clip the database does not hold (404 not_found)."""


class OtherDatabase(Conflict, BlendError):
    """A clip reference is for another database version (409 conflict)."""


class MethodUnavailable(UnknownBlendMethod, BlendError):
    """A method this blender does not offer: unknown, or its checkpoint not loaded (422)."""


def split_transition(nframes: int) -> tuple[int, int]:
    """(tail frames of A, head frames of B) for a transition of n frames."""
    return nframes // 2, nframes - nframes // 2


def clip_budget(clip_frames: int, head_wanted: int, tail_wanted: int) -> tuple[int, int]:
    """(head, tail) a clip of `clip_frames` frames can give up to its two transitions."""
    available = max(0, clip_frames - TARGET_FRAMES)
    head = min(head_wanted, available)
    tail = min(tail_wanted, available - head)
    return head, tail


def frame_contacts(
    skeleton: Skeleton, feet: tuple[int, int, int, int], rotations: np.ndarray, root: np.ndarray, fps: float
) -> np.ndarray:
    """(T, 4) foot contacts of frames, by the same rule the database build uses."""
    positions = joint_positions(skeleton, rotations, root, list(feet))
    thresholds = np.array([ANKLE_HEIGHT_THRESHOLD_M, TOE_HEIGHT_THRESHOLD_M] * 2)
    return foot_contacts(positions, fps, thresholds).astype(np.float64)


def pad_context(rotations: np.ndarray, root: np.ndarray, frames: int = CONTEXT_FRAMES) -> tuple[np.ndarray, np.ndarray]:
    """The last `frames` frames, the first one repeated in front when there are fewer."""
    if len(rotations) == 0:
        raise BlendError("a transition needs at least one frame before it", field="clips")
    if len(rotations) >= frames:
        return rotations[-frames:], root[-frames:]
    missing = frames - len(rotations)
    return (
        np.concatenate([np.repeat(rotations[:1], missing, axis=0), rotations]),
        np.concatenate([np.repeat(root[:1], missing, axis=0), root]),
    )


def pad_target(rotations: np.ndarray, root: np.ndarray, frames: int = TARGET_FRAMES) -> tuple[np.ndarray, np.ndarray]:
    """The first `frames` frames, the last one repeated when there are fewer."""
    rotations, root = rotations[:frames], root[:frames]
    if len(rotations) == 0:
        raise BlendError("a transition needs at least one frame after it", field="clips")
    missing = frames - len(rotations)
    if missing:
        rotations = np.concatenate([rotations, np.repeat(rotations[-1:], missing, axis=0)])
        root = np.concatenate([root, np.repeat(root[-1:], missing, axis=0)])
    return rotations, root


def check_method(method: str, models: Mapping[str, TransitionNetwork]) -> None:
    spec = get_method(method)
    if spec is None:
        raise MethodUnavailable(f"unknown method {method!r}; choose one of {', '.join(method_names())}", "method")
    if spec.learned and method not in models:
        raise MethodUnavailable(
            f"method {method!r} needs its trained checkpoint, which is not loaded in this service", "method")


def generate_transitions(
    method: str, windows: Sequence[Window], models: Mapping[str, TransitionNetwork], iterations: int | None = None
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Generated frames (rot (n, J, 4), root (n, 3)) of every window, in world coordinates.

    Learned methods run all windows in one forward pass (padded to the longest); closed-form
    ones run window by window (they are cheap). Seamed methods (transition_methods) then get
    the seam correction, continuing the target from `Window.seam_target` (its frames and those
    after); learned ones always do, and then the jerk-limited smoothing (`smoothing`): the
    network's frames wiggle between clips of different takes, the closed forms' do not.
    """
    check_method(method, models)
    if not windows:
        return []
    spec = get_method(method)
    assert spec is not None  # check_method raised otherwise
    if spec.fill is not None:
        fn = spec.fill
        filled = [fn(w.context_rot, w.context_root, w.target_rot, w.target_root, w.nmissing) for w in windows]
        return _correct_seams_grouped(filled, windows) if spec.seamed else filled
    model = models[method]
    x, nmissing, nvalid, transforms, _ = encode_windows(list(windows))
    out = model.infer(x, nmissing, nvalid, model.cfg.iterations if iterations is None else iterations)
    decoded = decode_windows(out, list(windows), transforms)
    generated = _correct_seams_grouped(decoded, windows, smooth=True)
    # inputs are checked to be physical (frame_checks); this keeps NaN frames out whatever
    # the network does with them
    if not all(np.isfinite(rot).all() and np.isfinite(root).all() for rot, root in generated):
        raise BlendError(f"{method} produced non-finite frames for these clips (too far apart?)", field="clips")
    return generated


def _correct_seams_grouped(
    generated: Sequence[tuple[np.ndarray, ...]], windows: Sequence[Window], smooth: bool = False
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Seam correction of every window's (rot, root, ...), then with `smooth` the jerk-limited
    smoothing, one vectorised call per group of equal shapes (`indices_by_key`): per window it
    is a few dozen numpy calls on tiny arrays, which cost more than the model's forward pass on
    a batch of 60."""
    targets = [w.seam_target() for w in windows]
    groups = indices_by_key((len(w.context_rot), w.nmissing, len(t[0])) for w, t in zip(windows, targets, strict=True))
    corrected: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    for members in groups.values():
        rows = [
            (
                generated[i][0],
                generated[i][1],
                windows[i].context_rot,
                windows[i].context_root,
                targets[i][0],
                targets[i][1],
            )
            for i in members
        ]
        g_rot, g_root, c_rot, c_root, t_rot, t_root = (np.stack(column) for column in zip(*rows, strict=True))
        rot, root = correct_seams(g_rot, g_root, c_rot, c_root, t_rot, t_root)
        if smooth:
            rot, root = smooth_transition(rot, root, c_rot, c_root, t_rot, t_root)
        corrected.update({i: (rot[k], root[k]) for k, i in enumerate(members)})
    return [corrected[i] for i in range(len(windows))]
