"""Every stage's errors reach the gateway's client the same way whichever client met them:
the in-process one (domain object in this process) or the HTTP one (the real service app on a
loopback port) gives the same status, type, message and field, the field in the one path
format (proto.v1.errors), and the same envelope."""

from __future__ import annotations

import copy
import re
from collections.abc import Callable, Iterator
from contextlib import ExitStack

import pytest
from fastapi.testclient import TestClient

from gateway.app import create_app
from gateway.errors import GatewayError, error_body
from gateway.pipeline.http import HttpBlender, HttpRetrieval, HttpScheduler
from gateway.pipeline.inprocess import InProcessBlender, InProcessRetrieval, InProcessScheduler
from gateway.pipeline.orchestrator import Pipeline
from gateway.pipeline.stages import Stages
from gateway.scenes import SceneStore
from gateway.settings import GatewaySettings
from proto.v1.blend import BlendSegment
from proto.v1.common import ClipRef, ErrorEnvelope
from proto.v1.plan import Plan, Scene
from services.retrieval.domain.plan_track import PlanError, plan_track
from tests.gateway.fakes import SCENE, FakeBlender, FakeMatcher, FakeScheduler, fake_db
from tests.gateway.servers import serve
from tests.scheduler.test_errors import CASES, LIMIT

# names joined by dots, list indices in brackets: scene.locations[2].position, batch[3].story
FIELD_PATH = re.compile(r"^[a-z_]+(\[\d+\])*(\.[a-z_]+(\[\d+\])*)*$")
SETTINGS = GatewaySettings(connect_timeout_s=2.0, read_timeout_s=15.0, retries=0)


def _reported(call: Callable[[], object]) -> tuple:
    """What the gateway would answer for the error `call` raises: (status, body, headers)."""
    with pytest.raises(GatewayError) as info:
        call()
    status, body, headers = error_body(info.value)
    assert ErrorEnvelope.model_validate({"error": body.model_dump()})
    if body.field is not None:
        assert FIELD_PATH.match(body.field), body.field
    return status, body.model_dump(), headers


# --- scheduler: the real domain, its own error cases ---------------------------------------

SCENE_CASES = []
for case in CASES:
    try:  # the gateway's clients take a validated Scene: pydantic-level cases stop before them
        SCENE_CASES.append((case, Scene.model_validate(copy.deepcopy(case[2]))))
    except ValueError:
        continue


@pytest.fixture(scope="module")
def schedulers() -> Iterator[tuple[InProcessScheduler, HttpScheduler]]:
    from services.scheduler.app import create_app as scheduler_app
    from services.scheduler.domain import Scheduler
    from services.scheduler.settings import SchedulerSettings

    scheduler = Scheduler(SchedulerSettings(scheduler_max_story_chars=LIMIT))
    with serve(scheduler_app(scheduler)) as url:
        http = HttpScheduler(url, SETTINGS)
        yield InProcessScheduler(scheduler), http
        http.close()


def test_scene_cases_cover_domain_and_scene_errors() -> None:
    types = {case[3] for case, _ in SCENE_CASES}
    assert {"empty_story", "story_too_long", "unknown_location", "unreachable_location", "invalid_scene"} <= types


@pytest.mark.parametrize(("case", "scene"), SCENE_CASES, ids=[c[0] for c, _ in SCENE_CASES])
def test_scheduler_errors_are_the_same_through_both_clients(schedulers, case, scene) -> None:
    _, story, _, type_, field, text, status = case
    inprocess, http = schedulers
    local = _reported(lambda: inprocess.plan(story, scene, "rules", None))
    remote = _reported(lambda: http.plan(story, scene, "rules", None))
    assert local == remote
    assert (local[0], local[1]["type"], local[1]["field"]) == (status, type_, field)
    assert text in local[1]["message"]


# --- retrieval: the real plan checks (plan_track raises the PlanError the matcher does) ------

class CheckingMatcher(FakeMatcher):
    """FakeMatcher behind the real plan validation; with `failure`, that error in the stream
    after the first pick."""

    def __init__(self, failure: Callable[[], Exception] | None = None):
        super().__init__()
        self.failure = failure

    def match_plan(self, plan: Plan, *, seed: int = 0, start=None) -> Iterator:
        plan_track(plan)
        picks = super().match_plan(plan, seed=seed)
        return picks if self.failure is None else self._failing(picks)

    def _failing(self, picks: Iterator) -> Iterator:
        for i, pick in enumerate(picks):
            if i == 1:
                raise self.failure()
            yield pick


# name: (the error the matcher raises mid-stream, (status, type, field) the client sees, a part of
# its message, a part of the raised error's text the message must not show)
STREAM_FAILURES = {
    "caller's plan": (lambda: PlanError("plan.segments[1].path cannot be followed", "plan.segments[1].path"),
                      (422, "validation_error", "plan.segments[1].path"), "cannot be followed", None),
    # a bug, not the caller's input: the stage failing (502), the bug's text only in the log
    "retrieval bug": (lambda: RuntimeError("index 7 is out of the feature table"), (502, "stage_error", None),
                      "retrieval stage failed: Unexpected RuntimeError", "feature table"),
}


def _bad_plan(edit: Callable[[Plan], None]) -> Plan:
    plan = FakeScheduler().plan("Walk. Walk. Walk.", SCENE)
    edit(plan)
    return plan


RETRIEVAL_CASES = {
    "empty-text": (lambda p: setattr(p.segments[1], "text", "  "), "plan.segments[1].text"),
    "gap": (lambda p: setattr(p.segments[2], "start_s", 4.5), "plan.segments[2].start_s"),
    "duration": (lambda p: setattr(p, "duration_s", 7.0), "plan.duration_s"),
}


@pytest.fixture(scope="module")
def retrievals() -> Iterator[dict[str, tuple[InProcessRetrieval, HttpRetrieval]]]:
    from services.retrieval.app import create_app as retrieval_app

    with ExitStack() as stack:
        out = {}
        matchers = {"checks": CheckingMatcher()} | {
            name: CheckingMatcher(failure) for name, (failure, *_) in STREAM_FAILURES.items()}
        for name, matcher in matchers.items():
            url = stack.enter_context(serve(retrieval_app(matcher=matcher)))
            http = HttpRetrieval(url, SETTINGS)
            stack.callback(http.close)
            out[name] = (InProcessRetrieval(matcher), http)
        yield out


@pytest.mark.parametrize("name", RETRIEVAL_CASES)
def test_retrieval_plan_errors_are_the_same_through_both_clients(retrievals, name: str) -> None:
    edit, field = RETRIEVAL_CASES[name]
    inprocess, http = retrievals["checks"]
    local = _reported(lambda: inprocess.match(_bad_plan(edit), 0))
    remote = _reported(lambda: http.match(_bad_plan(edit), 0))
    assert local == remote
    assert (local[0], local[1]["type"], local[1]["field"]) == (422, "validation_error", field)


@pytest.mark.parametrize("name", STREAM_FAILURES)
def test_retrieval_error_in_the_stream_is_the_same_through_both_clients(retrievals, name: str) -> None:
    _, expected, shown, hidden = STREAM_FAILURES[name]
    inprocess, http = retrievals[name]
    plan = FakeScheduler().plan("Walk. Walk. Walk.", SCENE)
    local = _reported(lambda: list(inprocess.match(plan, 0)))
    remote = _reported(lambda: list(http.match(plan, 0)))
    assert local == remote
    assert (local[0], local[1]["type"], local[1]["field"]) == expected
    assert shown in local[1]["message"]
    assert hidden is None or hidden not in local[1]["message"]


# --- blender: the real Blender on a synthetic database --------------------------------------

@pytest.fixture(scope="module")
def blenders(tmp_path_factory) -> Iterator[dict[str, tuple[InProcessBlender, HttpBlender]]]:
    from services.blender.app import create_app as blender_app
    from services.blender.domain import Blender
    from services.blender.settings import BlenderSettings
    from tests.blender.conftest import make_db, tiny_model

    tmp = tmp_path_factory.mktemp("blender")
    db = make_db(tmp)
    settings = BlenderSettings(blender_checkpoint_dir=tmp / "ckpt", blender_threads=1)
    with ExitStack() as stack:
        out = {}
        for name, model in (("model", tiny_model()), ("no-model", None)):
            blender = Blender(db, model, settings)
            url = stack.enter_context(serve(blender_app(settings, blender)))
            http = HttpBlender(url, SETTINGS)
            stack.callback(http.close)
            out[name] = (InProcessBlender(blender), http)
        out["db"] = db  # type: ignore[assignment]
        yield out


def _segments(db, edit: Callable[[list[dict]], None] | None = None) -> list[BlendSegment]:
    refs = [{"db_version": db.version, "clip_id": i, "start": 0, "stop": 40} for i in range(3)]
    if edit is not None:
        edit(refs)
    return [BlendSegment(clip=ClipRef(**ref), segment_index=i) for i, ref in enumerate(refs)]


BLEND_CASES = {
    # (blender, method, transition frames, edit of the clip references) -> status, type, field
    "unknown-clip": (("model", "pmt", 10, lambda r: r[1].update(clip_id=4242)),
                     (404, "not_found", "segments[1].clip.clip_id")),
    "other-database": (("model", "pmt", 10, lambda r: r[2].update(db_version="another")),
                       (409, "conflict", "segments[2].clip.db_version")),
    "frame-range": (("model", "pmt", 10, lambda r: r[0].update(stop=10_000)),
                    (422, "validation_error", "segments[0].clip.stop")),
    "transition-length": (("model", "pmt", 0, None), (422, "validation_error", "transition_frames")),
    "no-checkpoint": (("no-model", "pmt", 10, None), (422, "unknown_blend_method", "blend_method")),
}


@pytest.mark.parametrize("name", BLEND_CASES)
def test_blender_errors_are_the_same_through_both_clients(blenders, name: str) -> None:
    (which, method, frames, edit), expected = BLEND_CASES[name]
    inprocess, http = blenders[which]
    segments = _segments(blenders["db"], edit)
    local = _reported(lambda: list(inprocess.blend(iter(segments), method, frames)))
    remote = _reported(lambda: list(http.blend(iter(segments), method, frames)))
    assert local == remote
    assert (local[0], local[1]["type"], local[1]["field"]) == expected


# --- the gateway's answer: the same envelope from both shapes -------------------------------

def test_generate_answers_the_same_envelope_in_process_and_distributed(schedulers) -> None:
    inprocess, http = schedulers
    park = Scene.model_validate(copy.deepcopy(CASES[0][2]))
    answers = []
    for scheduler in (inprocess, http):
        stages = Stages(scheduler, InProcessRetrieval(FakeMatcher()), InProcessBlender(FakeBlender()))
        pipeline = Pipeline(stages, fake_db(), SETTINGS, SceneStore({"park": park}))
        with TestClient(create_app(SETTINGS, pipeline=pipeline)) as client:
            r = client.post("/v1/generate", json={"story": "He walks to the castle.", "scene_name": "park"})
            answers.append((r.status_code, r.json()))
    assert answers[0] == answers[1]
    status, body = answers[0]
    assert status == 422 and set(body) == {"error"} and set(body["error"]) == {"type", "message", "field"}
    assert (body["error"]["type"], body["error"]["field"]) == ("unknown_location", "story")
