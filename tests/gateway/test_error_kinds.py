"""Each failure kind of proto.v1.errors, and a stage's bug and its work cut by the deadline, met
by each stage (scheduler, retrieval, blender) when it is called and in its stream, reaches the
gateway's client the same way in both deployment shapes: the in-process stage client (the
embedded pipeline's) and the HTTP one against the real stage app on a loopback port (the
blender over its WebSocket, retrieval's stream failures as its in-band line) give the same
status, body and headers, and the status and type the kind says."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import ExitStack

import pytest

from gateway.pipeline.deadline import stage_deadline
from gateway.pipeline.http import HttpBlender, HttpRetrieval, HttpScheduler
from gateway.pipeline.inprocess import InProcessBlender, InProcessRetrieval, InProcessScheduler
from gateway.settings import GatewaySettings
from motioncore import budget
from proto.v1 import errors as kinds
from proto.v1.blend import BlendSegment
from proto.v1.common import ClipRef
from proto.v1.frames import FrameChunk
from tests.gateway.fakes import DB_VERSION, SCENE, FakeBlender, FakeMatcher, FakeScheduler
from tests.gateway.servers import serve
from tests.gateway.test_stage_errors import _reported

SETTINGS = GatewaySettings(connect_timeout_s=2.0, read_timeout_s=15.0, retries=0)
SECRET = "row 7 of the private feature table"  # a bug's text: logged, never sent
DEADLINE_S = 2.0  # the stage service is given less (gateway.pipeline.deadline.stage_headers)

# A stage raising each kind: the StageError it raises, and (status, type) the gateway's client sees.
KIND_CASES: dict[type[kinds.StageError], tuple[Callable[[], kinds.StageError], tuple[int, str]]] = {
    kinds.StageError: (lambda: kinds.StageError("segments[0].text is empty", "text"), (422, "validation_error")),
    kinds.BadRequest: (lambda: kinds.BadRequest("the message is not JSON"), (400, "bad_request")),
    kinds.NotFound: (lambda: kinds.NotFound("no clip 9", "clip_id"), (404, "not_found")),
    kinds.Conflict: (lambda: kinds.Conflict("for database v0", "db_version"), (409, "conflict")),
    kinds.UnknownBlendMethod: (lambda: kinds.UnknownBlendMethod("no checkpoint for pmt", "method"),
                               (422, "unknown_blend_method")),
    # a stage that is not ready, or says another one is not, is unavailable to the gateway's client
    kinds.NotReady: (lambda: kinds.NotReady("the index is still loading"), (503, "stage_unavailable")),
    kinds.StageUnavailable: (lambda: kinds.StageUnavailable("text model", "no answer"), (503, "stage_unavailable")),
    kinds.DeadlineExceeded: (lambda: kinds.DeadlineExceeded("reading the clips"), (503, "deadline_exceeded")),
    # a stage's own failure is the stage failing, to the gateway's client
    kinds.InternalError: (lambda: kinds.InternalError("Unexpected KeyError."), (502, "stage_error")),
    kinds.StageFailed: (lambda: kinds.StageFailed("the text model failed"), (502, "stage_error")),
}


def _bug() -> Exception:
    return RuntimeError(SECRET)


def _spin() -> Exception:
    """Work that looks at its budget, as the domains' loops do, until the deadline cuts it."""
    started = time.monotonic()
    while time.monotonic() - started < 10.0:
        budget.check("spinning through the scene")
        time.sleep(0.01)
    return AssertionError("the deadline never came")


# name: (what the stage raises, (status, type) the client sees, a part of the message, or None)
FAILURES: dict[str, tuple[Callable[[], Exception], tuple[int, str], str | None]] = {
    **{kind.__name__: (make, seen, None) for kind, (make, seen) in KIND_CASES.items()},
    "bug": (_bug, (502, "stage_error"), "stage failed: Unexpected RuntimeError"),
    "deadline": (_spin, (503, "deadline_exceeded"), "stage's work (spinning through the scene) took longer"),
}


def test_every_kind_has_a_case() -> None:
    assert set(KIND_CASES) == set(kinds.KINDS)
    assert len({kind.type for kind in kinds.KINDS}) == len(kinds.KINDS)


def _raise(name: str) -> None:
    raise FAILURES[name][0]()


# Stand-in domain objects that meet the failure `name` (None: none) when called (`where` "call")
# or at their stream's first item ("stream"); the real stage apps serve them. Each test sets both.

class FailingScheduler(FakeScheduler):
    name: str | None = "bug"
    where = "call"

    def plan(self, story, scene, backend="rules", vocabulary=None, gait_speeds=None):
        if self.name is None:
            return super().plan(story, scene, backend, vocabulary)
        _raise(self.name)


class FailingMatcher(FakeMatcher):
    name: str | None = "bug"
    where = "call"

    def match_plan(self, plan, *, seed=0, start=None):
        if self.name is None:
            return super().match_plan(plan, seed=seed, start=start)
        if self.where == "call":
            _raise(self.name)
        return self._failing()

    def _failing(self) -> Iterator:
        _raise(self.name)
        yield


class FailingBlender(FakeBlender):
    name: str | None = "bug"
    where = "call"

    def blend_stream(self, segments, method="pmt", transition_frames=10):
        if self.name is None:
            return super().blend_stream(segments, method, transition_frames)
        if self.where == "call":
            _raise(self.name)
        return self._failing()

    def _failing(self) -> Iterator[FrameChunk]:
        _raise(self.name)
        yield


CASES = [("scheduler", "call", name) for name in FAILURES] + [
    (stage, where, name) for stage in ("retrieval", "blender") for where in ("call", "stream") for name in FAILURES]


@pytest.fixture(scope="module")
def stages() -> Iterator[dict[str, tuple]]:
    """stage -> (its stand-in, the in-process client of it, the HTTP client of the real app
    serving it, that app's URL)."""
    from services.blender.app import create_app as blender_app
    from services.blender.settings import BlenderSettings
    from services.retrieval.app import create_app as retrieval_app
    from services.scheduler.app import create_app as scheduler_app

    scheduler, matcher, blender = FailingScheduler(), FailingMatcher(), FailingBlender()
    with ExitStack() as stack:
        out = {}
        for stage, domain, app, local, remote in (
            ("scheduler", scheduler, scheduler_app(scheduler), InProcessScheduler, HttpScheduler),
            ("retrieval", matcher, retrieval_app(matcher=matcher), InProcessRetrieval, HttpRetrieval),
            ("blender", blender, blender_app(BlenderSettings(), blender), InProcessBlender, HttpBlender),
        ):
            url = stack.enter_context(serve(app))
            http = remote(url, SETTINGS)
            stack.callback(http.close)
            out[stage] = (domain, local(domain), http, url)
        yield out


def _run(stage: str, client) -> Callable[[], object]:
    plan = FakeScheduler().plan("Walk. Walk.", SCENE)
    if stage == "scheduler":
        return lambda: client.plan("Walk to the gate.", SCENE, "rules", None)
    if stage == "retrieval":
        return lambda: list(client.match(plan, 0))
    segments = [BlendSegment(clip=ClipRef(db_version=DB_VERSION, clip_id=i, start=0, stop=30), segment_index=i)
                for i in range(2)]
    return lambda: list(client.blend(iter(segments), "inertialization", 10))


def _answer(stage: str, client) -> tuple:
    with stage_deadline(DEADLINE_S):
        return _reported(_run(stage, client))


@pytest.mark.parametrize(("stage", "where", "name"), CASES, ids=["-".join(case) for case in CASES])
def test_a_failure_reads_the_same_in_process_and_over_http(stages, stage: str, where: str, name: str) -> None:
    domain, inprocess, http, _ = stages[stage]
    domain.name, domain.where = name, where
    local = _answer(stage, inprocess)
    remote = _answer(stage, http)
    assert local == remote
    status, body, headers = local
    _, (want_status, want_type), shown = FAILURES[name]
    assert (status, body["type"]) == (want_status, want_type), body
    assert SECRET not in body["message"]
    if shown is not None:
        assert shown in body["message"], body
    if status == 503:
        assert int(headers["Retry-After"]) >= 1


GATEWAY_CASES = [("scheduler", "call", "NotFound"), ("retrieval", "call", "bug"), ("retrieval", "stream", "NotReady"),
                 ("blender", "call", "UnknownBlendMethod"), ("blender", "stream", "deadline")]


@pytest.mark.parametrize(("stage", "where", "name"), GATEWAY_CASES, ids=["-".join(c) for c in GATEWAY_CASES])
def test_the_gateway_answers_a_failure_the_same_over_http_and_the_websocket_in_both_shapes(
    stages, stage: str, where: str, name: str
) -> None:
    """POST /v1/generate answers the failure as its status and envelope, WS /v1/stream sends the
    same body as its error message; embedded and distributed alike."""
    from fastapi.testclient import TestClient

    from gateway.app import create_app
    from gateway.pipeline.orchestrator import Pipeline
    from gateway.pipeline.stages import Stages
    from gateway.scenes import SceneStore
    from tests.gateway.fakes import fake_db

    for other, (domain, *_) in stages.items():
        domain.name, domain.where = (name, where) if other == stage else (None, "call")
    settings = GatewaySettings(connect_timeout_s=2.0, read_timeout_s=15.0, retries=0, stage_deadline_s=DEADLINE_S)
    request = {"story": "Walk. Walk.", "scene_name": "yard", "format": "json"}
    answers = []
    for shape in ("in-process", "http"):
        clients = [stages[s][1] if shape == "in-process" else remote(stages[s][3], settings)
                   for s, remote in (("scheduler", HttpScheduler), ("retrieval", HttpRetrieval),
                                     ("blender", HttpBlender))]
        pipeline = Pipeline(Stages(*clients), fake_db(), settings, SceneStore({"yard": SCENE}))
        with TestClient(create_app(settings, pipeline=pipeline)) as client:
            r = client.post("/v1/generate", json=request)
            with client.websocket_connect("/v1/stream") as ws:
                ws.send_json(request)
                while (message := ws.receive_json())["type"] != "error":
                    assert message["type"] != "done", message
        answers.append((r.status_code, r.json(), message["error"]))
    assert answers[0] == answers[1]
    status, body, sent = answers[0]
    assert body == {"error": sent}
    assert (status, sent["type"]) == FAILURES[name][1]


def test_the_blender_not_ready_is_not_ready_on_every_surface() -> None:
    """/readyz, POST /v1/blend and the WebSocket say one thing for a blender still loading, and
    the gateway's client of it hears that stage unavailable."""
    from fastapi.testclient import TestClient

    from services.blender.app import create_app as blender_app
    from services.blender.settings import BlenderSettings

    app = blender_app(BlenderSettings(), None)
    app.router.lifespan_context = _no_load  # stays loading
    with TestClient(app) as client:
        clip = {"db_version": DB_VERSION, "clip_id": 0, "start": 0, "stop": 30}
        answers = [client.get("/readyz"), client.post("/v1/blend", json={"segments": [{"clip": clip}]})]
        with client.websocket_connect("/v1/blend/stream") as ws:
            reply = ws.receive_json()
    for r in answers:
        assert (r.status_code, r.json()["error"]["type"], r.headers["Retry-After"]) == (503, "not_ready", "5")
    assert (reply["status"], reply["error"]["type"]) == (503, "not_ready")
    with serve(app) as url:
        http = HttpBlender(url, SETTINGS)
        try:
            status, body, headers = _reported(lambda: list(http.blend(iter([]), "inertialization", 10)))
        finally:
            http.close()
    assert (status, body["type"], headers["Retry-After"]) == (503, "stage_unavailable", "5")
    assert "blender" in body["message"] and "still loading" in body["message"]


class _no_load:
    def __init__(self, app) -> None:
        pass

    async def __aenter__(self) -> None:
        return None

    async def __aexit__(self, *exc: object) -> None:
        return None
