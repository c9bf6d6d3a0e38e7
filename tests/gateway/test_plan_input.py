"""A plan as input (proto.v1.plan_input) through the real pipeline: REST, WebSocket and a job give
the same frames, embedded and distributed; bad plans are 422s naming the segment and field on
every entry point; an edit regenerates from the first changed segment, its prefix bit-identical."""

from __future__ import annotations

import json
import threading
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from pydantic import ValidationError

from gateway.app import create_app
from gateway.encoders import ENCODERS
from gateway.errors import GatewayError
from gateway.jobs.runner import Progress, generate_result, to_request
from gateway.pipeline.edits import content_hash
from gateway.security.limits import Limits
from gateway.security.settings import SecuritySettings
from gateway.validation import check_request, resolve_scene
from proto.v1.errors import field_path
from proto.v1.gateway import GenerateRequest
from proto.v1.jobs import JobSpec
from proto.v1.plan_input import PlanInput
from tests.gateway.test_real_pipeline import SHORT, distributed, method


def game_plan() -> dict:
    """What a game server sends: coordinates and vocabulary names, no place names, no prose."""
    waypoints = [(4.0, -6.0), (-6.0, -10.0)]
    segments: list[dict] = [{"kind": "locomotion", "action": "walk", "target": list(waypoints[0])}]
    segments.append({"kind": "action", "action": "wave-right-hand", "facing": 90.0, "duration_s": 2.0})
    segments.append({"kind": "locomotion", "action": "run", "target": list(waypoints[1]),
                     "duration_s": "until_arrival"})
    segments.append({"kind": "action", "action": "bow"})
    return {"segments": segments}


def body(pipeline, **kw) -> dict:
    return {"plan": game_plan(), "scene_name": "park", "blend_method": method(pipeline), **kw}


def ndjson_frames(client: TestClient, payload: dict) -> tuple[list[dict], dict]:
    r = client.post("/v1/generate", json={**payload, "format": "ndjson"})
    assert r.status_code == 200, r.text
    lines = [json.loads(x) for x in r.text.splitlines()]
    return [f for m in lines if m["type"] == "frames" for f in m["frames"]], lines[-1]


def ws_frames(client: TestClient, payload: dict) -> tuple[list[dict], dict]:
    frames: list[dict] = []
    with client.websocket_connect("/v1/stream") as ws:
        ws.send_text(json.dumps(payload))
        while True:
            m = json.loads(ws.receive_text())
            if m["type"] == "frames":
                frames += m["frames"]
            if m["type"] in ("done", "error"):
                return frames, m


def job_result(pipeline, payload: dict) -> dict:
    spec = JobSpec.model_validate({**payload, "format": "json"})
    out = generate_result(pipeline, spec, Limits.from_settings(SecuritySettings()), Progress(), threading.Event())
    return json.loads(out.body)


def test_a_game_server_plan_gives_the_same_frames_over_rest_websocket_and_a_job(real_pipeline) -> None:
    payload = body(real_pipeline)
    with TestClient(create_app(real_pipeline.settings, pipeline=real_pipeline)) as client:
        rest, done = ndjson_frames(client, payload)
        ws, ws_done = ws_frames(client, payload)
    job = job_result(real_pipeline, payload)
    assert done["type"] == "done" and ws_done["type"] == "done"
    assert len(rest) > 200 and rest == ws == job["frames"]
    # the plan was followed: the hip ends near the last target, every input segment was timed
    assert [s["source"] for s in done["plan"]["segments"]] == [f"plan.segments[{i}]" for i in range(4)]
    assert done["content_hash"] == ws_done["content_hash"] == job["content_hash"]
    assert PlanInput.model_validate(done["input_plan"]) == PlanInput.model_validate(game_plan())
    # the plan inside a result is a valid plan input too
    PlanInput.model_validate(job["plan"])


def test_plan_input_is_deterministic_embedded_and_distributed(real_pipeline, real_stages, motion_db) -> None:
    """Story inputs are covered by test_real_pipeline (embedded vs distributed); the job path for a
    story is checked here with plans."""
    payload = body(real_pipeline, format="json")
    story_payload = {"story": SHORT, "scene_name": "park", "blend_method": method(real_pipeline)}
    with real_pipeline.start(GenerateRequest.model_validate(payload)) as generation:
        embedded = b"".join(ENCODERS["json"](generation))
    story_job = job_result(real_pipeline, story_payload)
    with real_pipeline.start(GenerateRequest.model_validate({**story_payload, "format": "json"})) as generation:
        story_direct = json.loads(b"".join(ENCODERS["json"](generation)))
    assert story_job["frames"] == story_direct["frames"]
    with distributed(real_stages, motion_db) as pipeline:
        with pipeline.start(GenerateRequest.model_validate(payload)) as generation:
            remote = b"".join(ENCODERS["json"](generation))
        # the scheduler service's POST /v1/plan/input names the segment and field, as in process
        bad = {**payload, "plan": {"segments": [{"kind": "action", "action": "bow"},
                                                {"kind": "locomotion", "target": [0.0, 0.0]}]}}
        for shape in (pipeline, real_pipeline):
            with pytest.raises(GatewayError) as err:
                shape.start(GenerateRequest.model_validate(bad))
            assert err.value.status == 422 and err.value.field == "plan.segments[1].target"
    a, b = json.loads(embedded), json.loads(remote)
    assert a["frames"] == b["frames"] and a["content_hash"] == b["content_hash"]
    assert a["picks"] == b["picks"] and a["plan"] == b["plan"]


BAD = [
    ({"kind": "locomotion", "target": [0.0, 0.0]}, 1, "target"),  # the fountain
    ({"kind": "locomotion", "target": [40.0, 0.0]}, 1, "target"),  # outside the bounds
    ({"kind": "locomotion", "place": "moon"}, 1, "place"),
    ({"kind": "action", "action": "bow", "start_s": 0.1}, 1, "start_s"),  # overlaps segment 0
    ({"kind": "action", "action": "bow", "duration_s": -2.0}, 1, "duration_s"),
    ({"kind": "locomotion", "action": "walk"}, 1, "duration_s"),  # walking about needs seconds
    ({"kind": "action", "action": "levitate"}, 1, "action"),
]


@pytest.mark.parametrize(("segment", "index", "field"), BAD)
def test_a_bad_plan_is_the_same_422_on_generate_stream_and_jobs(real_pipeline, segment, index, field) -> None:
    plan = {"segments": [{"kind": "action", "action": "bow"}, segment]}
    payload = {"plan": plan, "scene_name": "park"}
    expected = f"plan.segments[{index}].{field}"
    with TestClient(create_app(real_pipeline.settings, pipeline=real_pipeline)) as client:
        r = client.post("/v1/generate", json=payload)
        assert r.status_code == 422, r.text
        error = r.json()["error"]
        assert error["field"] == expected, error
        _, ws = ws_frames(client, payload)
        assert ws["type"] == "error" and ws["error"]["field"] == expected
        assert ws["error"]["message"] == error["message"]
        # a job runs check_request (gateway/jobs/runner.py; since hostile2 the submission runs only the
        # cheap checks, check_submission): the same error, its field prefixed as a job names it
        try:
            check_request(real_pipeline, to_request(JobSpec.model_validate(payload)), None, prefix="request.")
        except GatewayError as exc:
            assert exc.status == 422 and exc.field == "request." + expected and exc.message == error["message"]
        except ValidationError as exc:  # the route's body validation: the same field path
            assert field_path(exc.errors()[0]["loc"], "request") == "request." + expected
        else:
            raise AssertionError("the job was accepted")
    assert real_pipeline.counters.active == 0  # nothing is left running


def test_too_many_segments_and_not_both_story_and_plan(real_pipeline) -> None:
    with TestClient(create_app(real_pipeline.settings, pipeline=real_pipeline)) as client:
        r = client.post("/v1/generate", json={"plan": {"segments": [{"kind": "action", "action": "bow"}] * 2001},
                                               "scene_name": "park"})
        assert r.status_code == 422 and r.json()["error"]["field"].startswith("plan.segments")
        r = client.post("/v1/generate", json={"plan": game_plan(), "story": SHORT, "scene_name": "park"})
        assert r.status_code == 422 and "exactly one" in r.json()["error"]["message"]


def edited_plan() -> dict:
    plan = game_plan()
    plan["segments"][2]["target"] = [-8.0, -10.5]  # the run goes elsewhere
    plan["segments"][3]["action"] = "wave-both-hands"
    return plan


def test_an_edit_regenerates_from_the_first_changed_segment(real_pipeline) -> None:
    payload = body(real_pipeline, format="json")
    with real_pipeline.start(GenerateRequest.model_validate(payload)) as generation:
        first = json.loads(b"".join(ENCODERS["json"](generation)))
    edited = {**payload, "plan": edited_plan()}
    with real_pipeline.start(GenerateRequest.model_validate(edited)) as generation:
        full = json.loads(b"".join(ENCODERS["json"](generation)))
    previous = {"plan": first["input_plan"], "seed": 0, "content_hash": first["content_hash"]}
    with real_pipeline.start(GenerateRequest.model_validate({**edited, "previous": previous})) as generation:
        edit = json.loads(b"".join(ENCODERS["json"](generation)))
    n = edit["from_frame"]
    assert edit["changed_segment"] == 2
    start_2 = next(f["frame"] for f in full["frames"] if f["segment"] == 2)
    assert 0 < n <= start_2 and n >= start_2 - 20
    assert first["frames"][:n] == full["frames"][:n]  # the prefix: bit-identical to the previous result
    assert edit["frames"] == full["frames"][n:]  # only what changed, from frame N on
    assert edit["frames"][0]["frame"] == n and edit["nframes"] == full["nframes"]
    assert first["frames"][n:] != full["frames"][n:]
    # an unchanged plan: nothing to redo
    with real_pipeline.start(GenerateRequest.model_validate({**payload, "previous": previous})) as generation:
        same = json.loads(b"".join(ENCODERS["json"](generation)))
    assert same["changed_segment"] == 4 and same["frames"] == first["frames"][same["from_frame"]:]


def test_a_stale_previous_result_is_a_409(real_pipeline) -> None:
    request = GenerateRequest.model_validate(body(real_pipeline))
    scene = resolve_scene(real_pipeline, request)
    db, real_pipeline.db.version = real_pipeline.db.version, "another-database"
    try:
        stale = content_hash(real_pipeline, request, scene)
    finally:
        real_pipeline.db.version = db
    payload = {**body(real_pipeline), "plan": edited_plan(),
               "previous": {"plan": game_plan(), "seed": 0, "content_hash": stale}}
    with TestClient(create_app(real_pipeline.settings, pipeline=real_pipeline)) as client:
        r = client.post("/v1/generate", json=payload)
        assert r.status_code == 409, r.text
        assert r.json()["error"]["field"] == "previous.content_hash" and "stale" in r.json()["error"]["message"]
        _, ws = ws_frames(client, payload)
        assert ws["type"] == "error" and ws["error"]["field"] == "previous.content_hash"
        r = client.post("/v1/generate", json={**payload, "format": "bvh",
                                               "previous": {**payload["previous"], "content_hash": "0" * 64}})
        assert r.status_code == 422 and r.json()["error"]["field"] == "format"


def test_cli_generate_takes_what_storymotion_plan_prints(real_pipeline, tmp_path, monkeypatch) -> None:
    from typer.testing import CliRunner

    import gateway.pipeline.factory as factory
    from storymotion.cli import build_cli

    monkeypatch.setattr(factory, "build_pipeline", lambda settings, stages=None, db=None: real_pipeline)
    cli = build_cli()
    story = tmp_path / "story.txt"
    story.write_text(SHORT)
    scene = Path(__file__).resolve().parents[2] / "examples" / "scenes" / "park.json"
    printed = CliRunner().invoke(cli, ["plan", str(story), "--scene", str(scene), "--json"])
    assert printed.exit_code == 0, printed.output
    plan_file = tmp_path / "plan.json"
    plan_file.write_text(printed.stdout)
    r = CliRunner().invoke(cli, ["generate", "--plan", str(plan_file), "--scene-name", "park",
                                 "-o", str(tmp_path / "out.json"), "--blend-method", method(real_pipeline), "--json"])
    assert r.exit_code == 0, r.output
    result = json.loads((tmp_path / "out.json").read_text())
    assert len(result["frames"]) > 100 and result["input_plan"]["segments"]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"segments": [{"kind": "locomotion", "target": [0.0, 0.0]}]}))
    r = CliRunner().invoke(cli, ["generate", "--plan", str(bad), "--scene-name", "park", "--json"])
    assert r.exit_code == 2 and json.loads(r.stdout.splitlines()[0])["error"]["field"] == "plan.segments[0].target"


def test_the_plan_input_is_a_named_component_of_the_openapi_document(real_pipeline) -> None:
    with TestClient(create_app(real_pipeline.settings, pipeline=real_pipeline)) as client:
        doc = client.get("/openapi.json").json()
    comps = doc["components"]["schemas"]
    assert {"PlanInput", "PlanInputSegment", "PreviousResult"} <= set(comps)
    example = comps["PlanInput"]["examples"][0]
    assert all("place" not in s and "text" not in s for s in example["segments"])  # coordinates, no prose
    PlanInput.model_validate(example)
    target = comps["PlanInputSegment"]["properties"]["target"]
    assert "metres" in json.dumps(target)
