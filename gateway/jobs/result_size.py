"""How large a job's stored result will be, known from its plan: the store's cap agrees with the
body cap, and a job whose result cannot be stored is refused before anything is generated.

A stored result is the body (JSON, BVH or GLB) compressed with zlib (gateway.jobs.store). Its
size follows its frames x joints: 16.4 (BVH), 16.7 (JSON) and 16.9 (GLB) bytes per joint-frame
compressed, measured on the park story (2,012 frames x 21 joints, pmt; bench/RESULTS.md "Hostile
input"). STORED_BYTES_PER_JOINT_FRAME keeps 40 % above that.

- The cap (JobsSettings.max_result_bytes) defaults to what the largest body allows
  (gateway.validation.output_limit, from STORYMOTION_MAX_MOTION_S) at that rate, and never
  below 16 MiB: raising the motion limit raises it, so a job the body cap lets through is stored.
- An explicit cap below that is checked when the worker has planned the job: a result expected
  above it is a 413 result_too_large naming the cap, before any pick or frame is made (the size
  check after encoding stays, for a result that compresses worse than expected).
"""

from __future__ import annotations

from gateway.errors import GatewayError
from gateway.pipeline.framing import frame_count
from motioncore import CANONICAL_FPS

STORED_BYTES_PER_JOINT_FRAME = 24
FLOOR_BYTES = 16 * 1024 * 1024  # the cap before it followed the motion limit
MARGIN_BYTES = 1024 * 1024  # plan, picks, sources and metrics beside the frames


def expected_stored_bytes(joint_frames: int) -> int:
    """A stored result's compressed bytes for `joint_frames`, from above (frames only)."""
    return joint_frames * STORED_BYTES_PER_JOINT_FRAME


def result_cap(max_result_bytes: int | None, body_joint_frames: int) -> int:
    """The stored-result cap: the setting, or (None) the largest body's expected size, at least 16 MiB."""
    if max_result_bytes is not None:
        return int(max_result_bytes)
    return max(FLOOR_BYTES, expected_stored_bytes(body_joint_frames) + MARGIN_BYTES)


def check_result_size(duration_s: float, fps: float, njoints: int, cap: int) -> None:
    """413 result_too_large (field fps when 30 fps would fit, else story) when the job's result
    is expected above the store's cap."""
    nframes = frame_count(duration_s, fps)
    expected = expected_stored_bytes(nframes * njoints)
    if expected <= cap:
        return
    native = expected_stored_bytes(frame_count(duration_s, CANONICAL_FPS) * njoints)
    field = "fps" if native <= cap and fps > CANONICAL_FPS else "story"
    raise GatewayError(
        f"the result would hold {nframes} frames x {njoints} joints ({duration_s:.1f} s at {fps:g} fps), about "
        f"{expected:,} bytes compressed; stored job results are kept up to {cap:,} bytes "
        "(STORYMOTION_MAX_RESULT_BYTES): ask for a lower fps, or split the story",
        field=field, status=413, type="result_too_large")
