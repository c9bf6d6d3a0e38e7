"""The one client interface the gateway uses for each stage, whatever the deployment shape.

`InProcess*` clients (gateway.pipeline.inprocess) call the domain objects directly;
`Http*` clients (gateway.pipeline.http) talk to the stage services. Both raise the same
errors: `StageUnavailable` (-> 503 + Retry-After) when a stage cannot be reached, a
`GatewayError` with the offending field when the input is bad.

Streams are opened eagerly (`match` connects before returning) so that a stage that is down
is reported before the gateway's response has started, not as a broken stream.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Literal, Protocol

from proto.v1.blend import BlendSegment
from proto.v1.frames import FrameChunk
from proto.v1.plan import GaitSpeed, Plan, Scene
from proto.v1.plan_input import PlanInput
from proto.v1.retrieval import BusyClip, Pick, StartPose

Backend = Literal["rules", "llm"]  # the scheduler's story parser

# A stage's input field -> the GenerateRequest field it comes from (the rest pass through).
REQUEST_FIELDS = {"blender": {"method": "blend_method"}}


def request_field(stage: str, field: str | None) -> str | None:
    return REQUEST_FIELDS.get(stage, {}).get(field, field) if isinstance(field, str) else None


class PickStream(Protocol):
    """Picks in plan order, as they are made; `close()` stops matching."""

    def __iter__(self) -> Iterator[Pick]: ...
    def close(self) -> None: ...


class SchedulerClient(Protocol):
    name: str

    def plan(
        self, story: str, scene: Scene, backend: Backend, vocabulary: list[str] | None,
        gait_speeds: list[GaitSpeed] | None = None,
    ) -> Plan:
        """`gait_speeds` None: the speeds the client was built with (the gateway's database)."""
        ...

    def plan_input(
        self, plan: PlanInput, scene: Scene, vocabulary: list[str] | None, gait_speeds: list[GaitSpeed] | None = None,
    ) -> Plan:
        """Time a plan input (proto.v1.plan_input) in `scene`; errors name `plan.segments[i].<field>`."""
        ...

    def ready(self) -> bool: ...


class RetrievalClient(Protocol):
    name: str

    def match(
        self, plan: Plan, seed: int, start: StartPose | None = None, exclude: list[BusyClip] | None = None
    ) -> PickStream:
        """`start`: the pose to begin from (evaluation's seeded start poses); None: retrieval's choice.
        `exclude`: clips other characters play, and when (a story with several characters)."""
        ...

    def vocabulary(self) -> list[str]: ...
    def ready(self) -> bool: ...


class BlenderClient(Protocol):
    name: str

    def blend(self, segments: Iterable[BlendSegment], method: str, transition_frames: int) -> Iterator[FrameChunk]:
        """Frames (30 fps) of the clips with transitions, pulled lazily from `segments`."""
        ...

    def ready(self) -> bool: ...


@dataclass
class Stages:
    scheduler: SchedulerClient
    retrieval: RetrievalClient
    blender: BlenderClient

    def all(self) -> list[SchedulerClient | RetrievalClient | BlenderClient]:
        return [self.scheduler, self.retrieval, self.blender]

    def close(self) -> None:
        for stage in self.all():
            close = getattr(stage, "close", None)
            if close is not None:
                close()


__all__ = ["BlendSegment", "BlenderClient", "PickStream", "RetrievalClient", "SchedulerClient", "Stages"]
