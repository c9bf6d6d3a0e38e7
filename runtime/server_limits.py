"""The server limits, stated once: what the gateway's and the stage services' HTTP servers
hold a client to (runtime.httpserver applies them), and the settings that read them from the
environment (STORYMOTION_HEADER_TIMEOUT_S and the rest; the same variables for every server)."""

from __future__ import annotations

from dataclasses import dataclass

from pydantic import Field

from runtime.settings import StoryMotionSettings


@dataclass(frozen=True)
class ServerLimits:
    """What `run` holds a server to. The defaults here are the one statement of the server
    limits: ServerLimitSettings reads the same fields from the environment."""

    header_timeout_s: float = 10.0
    # 30 s for the gateway's bodies and the stages' alike: the gateway, a stage's only client,
    # stops waiting on a stage after its read timeout (STORYMOTION_READ_TIMEOUT_S, 30 s).
    body_timeout_s: float = 30.0
    max_connections: int = 256
    keep_alive_s: float = 5.0
    max_request_bytes: int = 1_048_576  # the largest WebSocket message (and BodyLimit's body)
    shutdown_grace_s: float = 10.0

    @classmethod
    def from_settings(cls, *settings: object) -> ServerLimits:
        """From settings objects with these fields (the first that has one gives it; the
        gateway's are split between GatewaySettings and SecuritySettings)."""
        values = {}
        for f in cls.__dataclass_fields__:
            for obj in settings:
                if hasattr(obj, f):
                    values[f] = getattr(obj, f)
                    break
        return cls(**values)


class ServerLimitSettings(StoryMotionSettings):
    """The server limits from the environment (STORYMOTION_HEADER_TIMEOUT_S and the rest), for
    the gateway and the stage services alike. Seconds a client may take to send its request
    headers, and to send its body (408 after); connections served at once (503 beyond); seconds
    an idle keep-alive connection is kept; seconds from SIGTERM to exit (open requests get half
    of it, then are cancelled; the process ends 1 s before it whatever still runs; Docker's is 10 s)."""

    header_timeout_s: float = Field(ServerLimits.header_timeout_s, gt=0)
    body_timeout_s: float = Field(ServerLimits.body_timeout_s, gt=0)
    max_connections: int = Field(ServerLimits.max_connections, ge=1)
    keep_alive_s: float = Field(ServerLimits.keep_alive_s, gt=0)
    shutdown_grace_s: float = Field(ServerLimits.shutdown_grace_s, ge=2)


class StageServerSettings(ServerLimitSettings):
    """A stage server's limits: the server limits, and a request body's bytes (413 beyond; a
    long plan to match is the largest body, larger than the gateway's)."""

    stage_max_request_bytes: int = 16 * 1_048_576
