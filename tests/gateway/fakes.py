"""Small fake stages and a synthetic 4-joint database for fast gateway tests (no models)."""

from __future__ import annotations

import threading
import time
import types
from collections.abc import Iterable, Iterator

import numpy as np

from gateway.pipeline.inprocess import InProcessBlender, InProcessRetrieval, InProcessScheduler
from gateway.pipeline.orchestrator import DatabaseView, Pipeline
from gateway.pipeline.stages import Stages
from gateway.scenes import SceneStore
from gateway.security.limits import Limits
from gateway.security.settings import SecuritySettings
from gateway.settings import GatewaySettings
from motioncore.rotations import yaw_quat
from motioncore.skeleton import Skeleton
from proto.v1.common import ClipRef
from proto.v1.errors import StageError
from proto.v1.frames import FrameChunk
from proto.v1.plan import Plan, Scene, Segment
from proto.v1.retrieval import Pick
from services.scheduler.domain.plan_input import plan_from_input
from services.scheduler.settings import SchedulerSettings

SKELETON = Skeleton(
    ("Hips", "LeftFoot", "LeftToe", "RightFoot", "RightToe"),
    (-1, 0, 1, 0, 3),
    np.array([[0, 0, 0], [0.1, -0.85, 0], [0, -0.05, 0.1], [-0.1, -0.85, 0], [0, -0.05, 0.1]], dtype=float),
    {2: np.array([0.0, 0.0, 0.05]), 4: np.array([0.0, 0.0, 0.05])},
)
DB_VERSION = "fake-db-1"
SCENE = Scene.model_validate(
    {
        "name": "yard",
        "bounds": {"min": [-50, -50], "max": [50, 500]},
        "start": {"position": [0, 0], "facing": 0},
        "locations": [{"name": "gate", "position": [0, 10]}],
    }
)


def fake_db() -> DatabaseView:
    return DatabaseView(
        version=DB_VERSION,
        skeleton=SKELETON,
        feet=(1, 2, 3, 4),
        rest_foot_heights_m=np.array([0.1, 0.05, 0.1, 0.05]),
        clip_names=[(f"dataset/clip_{i:03d}.bvh", "fake") for i in range(100)],
        attribution="Fake motion data, for tests.",
    )


class FakeError(StageError, ValueError):
    """A domain error like the stages raise (a StageError): it names the field."""

    status = 422
    type = "bad_story"


class FakeScheduler:
    """One 2 s walking segment per sentence, straight along +Z at 1 m/s."""

    # a plan input is timed by the real plan_from_input, which reads the scheduler's limits
    settings = SchedulerSettings()

    def plan_input(self, plan, scene, vocabulary=None, gait_speeds=None) -> Plan:
        return plan_from_input(self, plan, scene, vocabulary, gait_speeds)

    def plan(self, story: str, scene: Scene, backend: str = "rules", vocabulary=None) -> Plan:
        sentences = [s.strip() for s in story.split(".") if s.strip()]
        if any("explode" in s for s in sentences):
            raise FakeError("cannot explode", field="story")
        segments, t, z = [], 0.0, 0.0
        for i, text in enumerate(sentences):
            n = 60
            path = [[0.0, z + k / 30.0] for k in range(n + 1)]
            segments.append(
                Segment(
                    index=i,
                    text=text,
                    kind="locomotion",
                    action="walk",
                    gait="walk",
                    start_s=t,
                    end_s=t + 2.0,
                    path=path,
                    facing=[0.0] * (n + 1),
                    speed_mps=1.0,
                    duration_source="default",
                )
            )
            t += 2.0
            z += 2.0
        return Plan(
            scene=scene.name,
            duration_s=t,
            backend=backend,
            start_position=[0.0, 0.0],
            start_facing=0.0,
            segments=segments,
        )


class FakeMatcher:
    """One pick per segment; `gate` (if set) must be set before the last pick is made.
    `stretch`: locomotion segments take this times their planned frames (a slow arrival)."""

    def __init__(
        self, delay_s: float = 0.0, gate: threading.Event | None = None, repeat: int = 1, stretch: float = 1.0
    ):
        self.stretch = stretch
        self.db = types.SimpleNamespace(version=DB_VERSION)  # what the retrieval app reports
        self.delay_s = delay_s
        self.gate = gate
        self.repeat = repeat
        self.made = 0
        self.closed = threading.Event()
        self.gate_timed_out = False

    def vocabulary(self) -> list[str]:
        return ["walk", "run"]

    def match_plan(self, plan: Plan, *, seed: int = 0, start=None) -> Iterator[Pick]:
        try:
            frame = 0
            n = len(plan.segments)
            for seg in plan.segments:
                if seg.index == n - 1 and self.gate is not None and not self.gate.wait(timeout=10):
                    self.gate_timed_out = True
                for _ in range(self.repeat):
                    if self.delay_s:
                        time.sleep(self.delay_s)
                    nframes = round((seg.end_s - seg.start_s) * 30) // self.repeat
                    if seg.kind == "locomotion":
                        nframes = round(nframes * self.stretch)
                    self.made += 1
                    yield Pick(
                        segment_index=seg.index,
                        clip=ClipRef(db_version=DB_VERSION, clip_id=seg.index % 7 + seed % 3, start=0, stop=nframes),
                        output_start_frame=frame,
                        caption=f"a person walks ({seg.text})",
                        similarity=0.9,
                        feature_cost=0.1,
                        warnings=[],
                    )
                    frame += nframes
        finally:
            self.closed.set()


class FakeBlender:
    """Walks each pick's frames in place along +Z at 1 m/s (feet on the ground), no transitions.
    `gate` (if set) must be set before the last segment is blended."""

    methods = ("pmt", "interpolation", "inertialization")
    # what the blender service's GET /v1/blend/info reads of its blender (a result's content hash asks it)
    checkpoint_info: dict = {}
    max_transition = 70

    def __init__(self, gate: threading.Event | None = None):
        self.db = types.SimpleNamespace(version=DB_VERSION, skeleton=SKELETON, fps=30.0)
        self.closed = threading.Event()
        self.frames = 0
        self.gate = gate
        self.gate_timed_out = False
        self.last_segment = -1  # set by tests that gate

    def blend_stream(
        self, segments: Iterable, method: str = "pmt", transition_frames: int = 10
    ) -> Iterator[FrameChunk]:
        if method not in self.methods:
            raise FakeError(f"unknown blend method {method!r}", field="blend_method")
        try:
            start = 0
            for seg in segments:
                if self.gate is not None and seg.segment_index == self.last_segment:
                    self.gate_timed_out = not self.gate.wait(timeout=10)
                n = seg.clip.stop - seg.clip.start
                f = np.arange(start, start + n)
                root = np.stack([np.zeros(n), np.full(n, 0.95), f / 30.0], axis=1).astype(np.float32)
                rot = np.tile(np.array([1, 0, 0, 0], np.float32), (n, 5, 1))
                rot[:, 0] = yaw_quat(np.full(n, 0.0))
                self.frames += n
                yield FrameChunk(start, 30.0, root, rot, np.full(n, seg.segment_index, np.int32))
                start += n
        finally:
            self.closed.set()


def gateway_limits() -> Limits:
    """The request limits the gateway app builds its pipeline with (gateway.app.create_app)."""
    return Limits.from_settings(SecuritySettings())


def fake_pipeline(
    matcher: FakeMatcher | None = None, blender: FakeBlender | None = None, settings: GatewaySettings | None = None
) -> Pipeline:
    """A pipeline of fake stages, built as the gateway app builds its own: with the gateway's limits."""
    settings = settings or GatewaySettings()
    stages = Stages(
        InProcessScheduler(FakeScheduler()),
        InProcessRetrieval(matcher or FakeMatcher()),
        InProcessBlender(blender or FakeBlender()),
    )
    return Pipeline(stages, fake_db(), settings, SceneStore({"yard": SCENE}), gateway_limits())
