"""Gateway configuration: one pydantic-settings class (environment prefix STORYMOTION_)."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field

from runtime.server_limits import ServerLimitSettings
from runtime.service_auth import ServiceAuthSettings

REPO_ROOT = Path(__file__).resolve().parent.parent


class GatewaySettings(ServerLimitSettings, ServiceAuthSettings):
    """The gateway's settings; its HTTP server's limits (`storymotion serve`, `service gateway`)
    and the stage token are the fields every server shares (runtime.server_limits, runtime.service_auth)."""

    # "embedded": every stage in this process; "distributed": each stage over HTTP.
    gateway_mode: Literal["embedded", "distributed"] = "embedded"
    # Stage URLs (distributed mode); the token the stage services require when they serve
    # another address than loopback is ServiceAuthSettings' (runtime/service_auth.py).
    scheduler_url: str = "http://127.0.0.1:8001"
    retrieval_url: str = "http://127.0.0.1:8002"
    blender_url: str = "http://127.0.0.1:8003"
    # Where the gateway listens (`storymotion serve`, `storymotion service gateway`).
    gateway_host: str = "127.0.0.1"
    gateway_port: int = 8000
    # Seconds to open a connection to a stage, and to wait for each response or stream item.
    connect_timeout_s: float = 2.0
    read_timeout_s: float = 30.0
    # Extra attempts for idempotent stage calls (plan, vocabulary, readiness), and the pause between.
    retries: int = 2
    retry_backoff_s: float = 0.2
    # Retry-After (seconds) sent with a 503 when a stage is down.
    retry_after_s: int = 5
    # The motion database (skeleton, clip names, attribution, metrics) and the named scenes.
    db_dir: Path = REPO_ROOT / ".cache" / "storymotion" / "db"
    scenes_dir: Path = REPO_ROOT / "examples" / "scenes"
    # Rigs the server holds (every *.bvh and *.glb here), to retarget to by name (`rig.name`).
    rigs_dir: Path = REPO_ROOT / "examples" / "rigs"
    # Static files of the web player, served at /.
    web_dir: Path = REPO_ROOT / "gateway" / "web"
    # Limits on requests (each answered with a 4xx naming the field; the others are in
    # gateway/security/settings.py).
    max_story_chars: int = 20_000
    # Frames x joints of one body result (json, bvh, glb; 413 output_too_large, field fps or
    # story). None: the longest motion the limits allow (STORYMOTION_MAX_MOTION_S, 600 s) at the
    # native 30 fps on the database's skeleton (21 joints: 378,000), so the two limits agree: a
    # higher fps or a rig with more joints gets less motion. A JSON result is about 40 bytes
    # per joint-frame. Streams (ndjson, sse, binary, the WebSocket) have no per-request total:
    # they are for motion of any length, paced by stream_frames_per_s_per_key.
    max_output_joint_frames: int | None = Field(None, ge=1000)
    # Frames x joints of the body generations one API key has open at once on this gateway
    # process (429 too_much_output + Retry-After): three of the largest results.
    max_output_joint_frames_per_key: int = Field(1_200_000, ge=1000)
    # Frames per second of wall time one API key's streams may send together on this gateway
    # process (at their output fps); beyond it they are paced (not refused). 6,000: about three
    # generations at the pipeline's own speed (50-80x real time at 30 fps).
    stream_frames_per_s_per_key: float = Field(6000.0, gt=0)
    # One deadline for everything before the first byte of a generation (plan, open the pick
    # stream, first frames), whatever the retries: a stage that hangs is a 503 naming it within
    # this many seconds, below a client's usual 30 s timeout.
    stage_deadline_s: float = Field(20.0, gt=0)
    # Frames per JSON "frames" message (and per BVH write); the blender's chunks are split to this.
    frames_per_message: int = 30
    # Blender transition length, frames at 30 fps.
    transition_frames: int = 10
    # Edits resume at their first changed segment from checkpoints of earlier results kept in
    # memory (gateway.pipeline.resume): this many results (least recently used out first), at
    # most this many MiB each (fewer checkpoints beyond), each for this many seconds. 0: none.
    edit_checkpoint_results: int = Field(16, ge=0)
    edit_checkpoint_mb: int = Field(64, ge=1)
    edit_checkpoint_ttl_s: float = Field(1800.0, gt=0)
    # A story with several characters: characters generated at once, a thread each (None: one per
    # character; 1: one after the other). bench/RESULTS.md "Several characters" measures both.
    cast_workers: int | None = Field(None, ge=1)
