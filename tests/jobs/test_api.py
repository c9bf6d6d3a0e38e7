"""The jobs API and the security layer against a real Redis (no workers: jobs stay queued)."""

from __future__ import annotations

import asyncio
import logging

import pytest

from gateway.jobs import keys
from gateway.security.keys import KeyRing, check_bind, hash_key
from runtime.localnet import InsecureBind
from tests.gateway.fakes import SCENE
from tests.jobs.conftest import KEY_A, KEY_B, make_client, story

A = {"Authorization": f"Bearer {KEY_A}"}
B = {"X-API-Key": KEY_B}


@pytest.fixture
def keyed(gateway_env) -> None:
    # one key stored hashed (the recommended form), one raw (hashed when read)
    gateway_env(api_keys=f"alice=sha256:{hash_key(KEY_A)}, bob={KEY_B}")


def spec(text: str = "He walks.", **kw: object) -> dict:
    return {"story": text, "scene_name": "yard", **kw}


async def test_same_idempotency_key_same_job(gateway_env) -> None:
    async with make_client() as c:
        r1 = await c.post("/v1/jobs", json={"request": spec(idempotency_key="order-1")})
        r2 = await c.post("/v1/jobs", json={"request": spec(idempotency_key="order-1")})
        assert r1.status_code == r2.status_code == 202
        assert r1.json()["created"] == [True] and r2.json()["created"] == [False]
        assert r1.json()["jobs"][0]["id"] == r2.json()["jobs"][0]["id"]
        # concurrent retries of one key: still one job
        rs = await asyncio.gather(*[c.post("/v1/jobs", json={"request": spec(idempotency_key="order-2")})
                                    for _ in range(8)])
        assert sum(r.json()["created"][0] for r in rs) == 1
        assert len({r.json()["jobs"][0]["id"] for r in rs}) == 1
        # the same key for another request: refused, naming the field
        r = await c.post("/v1/jobs", json={"request": spec("He runs.", idempotency_key="order-1")})
        assert r.status_code == 409 and r.json()["error"]["field"] == "idempotency_key"
        # a key twice in one batch
        r = await c.post("/v1/jobs", json={"batch": [spec(idempotency_key="x"), spec(idempotency_key="x")]})
        assert r.status_code == 422 and r.json()["error"]["type"] == "duplicate_idempotency_key"
        assert r.json()["error"]["field"] == "batch[1].idempotency_key"
        # without keys, every submission is a new job; arq holds one queue entry per job
        r = await c.post("/v1/jobs", json={"batch": [spec(), spec()]})
        ids = [j["id"] for j in r.json()["jobs"]]
        assert r.status_code == 202 and len(set(ids)) == 2
        queue = await (await c._transport.app.state.redis.get()).zrange(keys.ARQ_QUEUE, 0, -1)  # type: ignore[attr-defined]
        assert {i.decode() for i in queue} >= set(ids)
        assert len(queue) == 4  # order-1, order-2 and the batch of 2: nothing duplicated


async def test_keys_required_and_jobs_private(keyed) -> None:
    async with make_client() as c:
        assert (await c.get("/healthz")).status_code == 200  # health is public
        for method, path in (("GET", "/v1/jobs"), ("POST", "/v1/jobs"), ("GET", "/v1/scenes"),
                             ("POST", "/v1/generate")):
            r = await c.request(method, path, json={})
            assert r.status_code == 401, (method, path)
            assert r.json()["error"]["type"] == "unauthorized"
            assert r.headers["WWW-Authenticate"].startswith("Bearer")
        r = await c.get("/v1/jobs", headers={"Authorization": "Bearer not-a-key-of-ours-at-all"})
        assert r.status_code == 401
        r = await c.post("/v1/jobs", json={"request": spec(idempotency_key="k")}, headers=A)
        assert r.status_code == 202
        job = r.json()["jobs"][0]["id"]
        for method, path in (("GET", f"/v1/jobs/{job}"), ("DELETE", f"/v1/jobs/{job}"),
                             ("GET", f"/v1/jobs/{job}/result"), ("GET", f"/v1/jobs/{job}/events")):
            r = await c.request(method, path, headers=B)
            # as for a job that does not exist: another key's ids are not confirmed
            assert r.status_code == 404, (method, path)
            assert r.json()["error"]["type"] == "not_found"
        assert (await c.get(f"/v1/jobs/{job}", headers=A)).status_code == 200
        # the listing is per key; the same idempotency key under another API key is another job
        assert [j["id"] for j in (await c.get("/v1/jobs", headers=A)).json()["jobs"]] == [job]
        assert (await c.get("/v1/jobs", headers=B)).json()["jobs"] == []
        rb = await c.post("/v1/jobs", json={"request": spec(idempotency_key="k")}, headers=B)
        assert rb.json()["jobs"][0]["id"] != job
        assert (await c.get("/v1/jobs/nosuchjob", headers=A)).status_code == 404


async def test_rate_limit_429_with_retry_after(gateway_env) -> None:
    gateway_env(rate_per_s="0.5", rate_burst="3")
    async with make_client() as c:
        codes = [(await c.get("/v1/jobs")).status_code for _ in range(4)]
        assert codes == [200, 200, 200, 429]
        r = await c.get("/v1/jobs")
        assert r.status_code == 429 and r.json()["error"]["type"] == "rate_limited"
        assert 1 <= int(r.headers["Retry-After"]) <= 2
        assert (await c.get("/healthz")).status_code == 200  # not counted, not limited


async def test_stream_concurrency_limit(gateway_env) -> None:
    gateway_env(max_streams_per_key="1")
    import httpx

    from gateway.app import create_app
    from tests.gateway.fakes import FakeMatcher, fake_pipeline

    app = create_app(pipeline=fake_pipeline(matcher=FakeMatcher(delay_s=0.3)))
    async with httpx.AsyncClient(transport=httpx.ASGITransport(app=app), base_url="http://127.0.0.1") as c:
        body = {"story": story(3), "scene_name": "yard"}
        r1, r2 = await asyncio.gather(c.post("/v1/generate", json=body), c.post("/v1/generate", json=body))
        codes = sorted([r1.status_code, r2.status_code])
        assert codes == [200, 429], codes
        limited = r1 if r1.status_code == 429 else r2
        assert limited.json()["error"]["type"] == "too_many_streams" and int(limited.headers["Retry-After"]) >= 1
        # the lease is released when the stream ends: the next one is served
        assert (await c.post("/v1/generate", json=body)).status_code == 200


async def test_size_limits_are_clear_4xx(gateway_env) -> None:
    gateway_env(max_request_bytes="4096", max_batch_jobs="3", max_scene_obstacles="2", max_motion_s="5",
                max_story_chars="200")
    async with make_client() as c:
        r = await c.post("/v1/generate", content=b'{"story": "' + b"a" * 5000 + b'"}',
                         headers={"Content-Type": "application/json"})
        assert r.status_code == 413 and r.json()["error"]["type"] == "request_too_large"
        r = await c.post("/v1/jobs", json={"batch": [spec()] * 4})
        assert r.status_code == 413 and r.json()["error"]["field"] == "batch"
        scene = SCENE.model_dump(mode="json")
        scene["obstacles"] = [{"kind": "circle", "center": [5.0, 5.0 + i], "radius": 0.2} for i in range(3)]
        r = await c.post("/v1/generate", json={"story": "He walks.", "scene": scene})
        assert r.status_code == 413 and r.json()["error"]["field"] == "scene.obstacles"
        r = await c.post("/v1/jobs", json={"request": {"story": "He walks.", "scene": scene}})
        assert r.status_code == 413 and r.json()["error"]["field"] == "request.scene.obstacles"
        # 3 sentences -> 6 s of motion > 5 s
        r = await c.post("/v1/generate", json={"story": story(3), "scene_name": "yard"})
        assert r.status_code == 422 and r.json()["error"]["type"] == "motion_too_long"
        assert r.json()["error"]["field"] == "story"
        r = await c.post("/v1/generate", json={"story": "x" * 201, "scene_name": "yard"})
        assert r.status_code == 413 and r.json()["error"]["field"] == "story"


async def test_cors_only_for_configured_origins(gateway_env) -> None:
    gateway_env(cors_origins="https://studio.example")
    async with make_client() as c:
        ok = await c.options("/v1/jobs", headers={"Origin": "https://studio.example",
                                                  "Access-Control-Request-Method": "POST"})
        assert ok.headers.get("access-control-allow-origin") == "https://studio.example"
        bad = await c.options("/v1/jobs", headers={"Origin": "https://evil.example",
                                                   "Access-Control-Request-Method": "POST"})
        assert "access-control-allow-origin" not in bad.headers
        r = await c.get("/v1/jobs", headers={"Origin": "https://evil.example"})
        assert "access-control-allow-origin" not in r.headers


async def test_jobs_without_redis_are_501(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("STORYMOTION_REDIS_URL", raising=False)
    async with make_client() as c:
        r = await c.post("/v1/jobs", json={"request": spec()})
        assert r.status_code == 501 and "Retry-After" not in r.headers  # not coming back by waiting


def test_bind_rules(caplog: pytest.LogCaptureFixture) -> None:
    empty = KeyRing({})
    with pytest.raises(InsecureBind, match="0.0.0.0"):
        check_bind("0.0.0.0", empty)
    with pytest.raises(InsecureBind):
        check_bind("192.168.1.20", empty)
    check_bind("0.0.0.0", KeyRing.parse(f"sha256:{hash_key(KEY_A)}", "test"))
    with caplog.at_level(logging.WARNING, logger="storymotion.gateway.security"):
        check_bind("127.0.0.1", empty)
        check_bind("::1", empty)
    assert "OPEN" in caplog.text


def test_app_refuses_public_bind_without_keys(monkeypatch: pytest.MonkeyPatch) -> None:
    from gateway.app import create_app
    from gateway.settings import GatewaySettings
    from tests.gateway.fakes import fake_pipeline

    monkeypatch.delenv("STORYMOTION_API_KEYS", raising=False)
    with pytest.raises(InsecureBind):
        create_app(GatewaySettings(gateway_host="0.0.0.0"), pipeline=fake_pipeline())
    monkeypatch.setenv("STORYMOTION_API_KEYS", f"sha256:{hash_key(KEY_A)}")
    create_app(GatewaySettings(gateway_host="0.0.0.0"), pipeline=fake_pipeline())


def test_keyring_parsing(tmp_path) -> None:
    f = tmp_path / "keys"
    f.write_text(f"# studio keys\nalice=sha256:{hash_key(KEY_A)}\n\n{KEY_B}  # raw, hashed on read\n")
    ring = KeyRing.from_settings(None, f)
    assert len(ring) == 2
    a = ring.lookup(KEY_A)
    assert a is not None and a.name == "alice" and a.key_id == hash_key(KEY_A)[:16]
    assert ring.lookup(KEY_B) is not None
    assert ring.lookup("storymotion_nope_nope_nope_nope") is None and ring.lookup(None) is None
    assert KEY_B not in repr(ring.__dict__)  # raw keys are not kept
    with pytest.raises(ValueError, match="too short"):
        KeyRing.parse("short", "test")


def test_websocket_needs_a_key_too(monkeypatch: pytest.MonkeyPatch) -> None:
    from starlette.testclient import TestClient
    from starlette.websockets import WebSocketDisconnect

    from gateway.app import create_app
    from tests.gateway.fakes import fake_pipeline

    monkeypatch.delenv("STORYMOTION_REDIS_URL", raising=False)
    monkeypatch.setenv("STORYMOTION_API_KEYS", f"sha256:{hash_key(KEY_A)}")
    with TestClient(create_app(pipeline=fake_pipeline())) as client:
        # refused in band (the web player shows it), then closed with 1008 (policy violation)
        with client.websocket_connect("/v1/stream") as ws:
            message = ws.receive_json()
            assert message["type"] == "error" and message["error"]["type"] == "unauthorized"
            with pytest.raises(WebSocketDisconnect) as closed:
                ws.receive_text()
            assert closed.value.code == 1008
        # browsers cannot set headers on a WebSocket: the key may come as ?api_key=
        with client.websocket_connect(f"/v1/stream?api_key={KEY_A}") as ws:
            ws.send_text('{"story": "He walks.", "scene_name": "yard"}')
            assert '"type":"plan"' in ws.receive_text()


async def test_a_job_no_worker_started_in_time_is_failed_as_expired(gateway_env) -> None:
    gateway_env(queue_expiry_s="60")
    async with make_client() as c:
        [job] = (await c.post("/v1/jobs", json={"request": spec()})).json()["jobs"]
        redis = await c._transport.app.state.redis.get()  # type: ignore[attr-defined]
        await redis.hset(keys.job(job["id"]), "created_at", repr(job["created_at"] - 121))  # as if 2 min old
        got = (await c.get(f"/v1/jobs/{job['id']}")).json()
        assert got["status"] == "failed" and got["error"]["type"] == "expired" and got["expires_at"]
        assert not await redis.sismember(keys.active_jobs("open"), job["id"])
