"""The HTTP service: streamed picks, frames by reference, vocabulary, readiness, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
from fastapi.testclient import TestClient

from evaluation.paper_paths import path_plan
from proto.v1.frames import decode_frame_chunk
from proto.v1.retrieval import Pick
from services.retrieval.app import create_app
from services.retrieval.settings import RetrievalSettings


@pytest.fixture(scope="module")
def client(matcher, retrieval_settings):
    with TestClient(create_app(retrieval_settings, matcher)) as c:
        yield c


def _body(seconds: float = 3.0) -> dict:
    return {"plan": path_plan("circle", duration_s=seconds).model_dump(), "seed": 2}


def test_ready_and_vocabulary(client, matcher) -> None:
    assert client.get("/healthz").json()["status"] == "ok"
    ready = client.get("/readyz")
    assert ready.status_code == 200 and ready.json()["db_version"] == matcher.db.version
    vocab = client.get("/v1/vocabulary").json()
    assert vocab["captions"] == matcher.vocabulary()


def test_match_streams_ndjson_picks_that_tile_the_plan(client, matcher) -> None:
    with client.stream("POST", "/v1/match", json=_body()) as r:
        assert r.status_code == 200
        assert r.headers["content-type"].startswith("application/x-ndjson")
        picks = [Pick.model_validate_json(line) for line in r.iter_lines() if line]
    # picks tile the output from frame 0 (a locomotion segment lasts until the character arrives)
    starts = [p.output_start_frame for p in picks]
    assert starts == [sum(p.nframes for p in picks[:i]) for i in range(len(picks))]
    direct = [p.model_dump() for p in matcher.match_plan(path_plan("circle", duration_s=3.0), seed=2)]
    assert [p.model_dump() for p in picks] == direct


def test_clip_frames_by_reference(client, matcher) -> None:
    r = client.get("/v1/clips/5/frames", params={"start": 2, "stop": 12, "rotation_deg": 90, "tx": 1.0, "tz": -2.0})
    assert r.status_code == 200
    chunk = decode_frame_chunk(r.content)
    assert chunk.nframes == 10
    raw = np.asarray(matcher.db.root_positions[matcher.db.clips[5].start + 2])
    # +90 degrees turns +Z into +X: (x, z) -> (z, -x), then the translation
    np.testing.assert_allclose(chunk.root_positions[0, [0, 2]], [raw[2] + 1.0, -raw[0] - 2.0], atol=1e-4)


@pytest.mark.parametrize(
    ("patch", "field"),
    [
        (lambda b: b["plan"]["segments"][0].update(text=""), "plan.segments[0].text"),
        (lambda b: b["plan"]["segments"][0].update(text="x" * 5000), "plan.segments[0].text"),
        (lambda b: b["plan"]["segments"][0].update(end_s=0.0), "plan.segments[0].end_s"),
        (lambda b: b["plan"].update(duration_s=-1.0), "plan.duration_s"),
        (lambda b: b.update(start={"clip_id": 999999, "frame": 0}), "start.clip_id"),
        (lambda b: b.update(start={"clip_id": 0, "frame": 99999}), "start.frame"),
    ],
)
def test_bad_match_requests_are_4xx_naming_the_field(client, patch, field: str) -> None:
    body = _body()
    patch(body)
    r = client.post("/v1/match", json=body)
    assert 400 <= r.status_code < 500, r.text
    assert r.json()["error"]["field"] == field
    assert r.json()["error"]["message"]


def test_nan_in_a_path_is_422(client) -> None:
    body = _body()
    body["plan"]["segments"][0]["path"][3] = [float("nan"), 0.0]
    r = client.post("/v1/match", content=json.dumps(body), headers={"content-type": "application/json"})
    assert r.status_code == 422
    assert r.json()["error"]["field"] == "plan.segments[0].path"


def test_unknown_clip_and_bad_range(client) -> None:
    r = client.get("/v1/clips/999999/frames")
    assert r.status_code == 404 and r.json()["error"]["field"] == "clip_id"
    r = client.get("/v1/clips/0/frames", params={"start": 5, "stop": 100000})
    assert r.status_code == 422 and r.json()["error"]["field"] == "stop"
    r = client.get("/v1/clips/0/frames", params={"start": -1})
    assert r.status_code == 422 and r.json()["error"]["field"] == "start"


def test_not_ready_until_loaded(tmp_path) -> None:
    app = create_app(RetrievalSettings(db_dir=tmp_path / "nothing", retrieval_build_if_missing=False))
    with TestClient(app) as c:
        r = c.get("/readyz")
        assert r.status_code == 503 and r.json()["error"]["type"] == "not_ready"
        r = c.get("/v1/vocabulary")
        assert r.status_code == 503 and r.json()["error"]["type"] == "not_ready"


def test_concurrent_matches_are_each_correct(client, matcher) -> None:
    from concurrent.futures import ThreadPoolExecutor

    texts = ["walk", "run", "walk happily", "walk like an old person"]

    def one(text: str) -> list[dict]:
        body = _body(4.0)
        body["plan"]["segments"][0]["text"] = text
        r = client.post("/v1/match", json=body)
        assert r.status_code == 200, r.text
        return [json.loads(line) for line in r.text.splitlines() if line]

    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(one, texts * 2))
    for text, picks in zip(texts * 2, results, strict=True):
        assert [p["output_start_frame"] for p in picks] == [
            sum(q["clip"]["stop"] - q["clip"]["start"] for q in picks[:i]) for i in range(len(picks))
        ]
        assert picks == results[texts.index(text)]  # same request, same answer
