"""Jobs run by real `storymotion worker` processes on a real Redis: results, progress stream,
cancellation, expiry, a worker SIGKILLed mid-job, Redis killed and restarted mid-batch."""

from __future__ import annotations

import asyncio
import json
import signal
import subprocess
import time

import httpx

from tests.jobs.conftest import make_client, story, wait_for

FINAL = {"complete", "failed", "cancelled"}


async def submit(c: httpx.AsyncClient, body: dict) -> list[str]:
    r = await c.post("/v1/jobs", json=body)
    assert r.status_code == 202, r.text
    return [j["id"] for j in r.json()["jobs"]]


async def record(c: httpx.AsyncClient, job_id: str) -> dict:
    """The job's Redis record (it names the worker running it)."""
    svc = await c._transport.app.state.jobs.service()  # type: ignore[attr-defined]
    return await svc.store.get(job_id)


async def sse_events(c: httpx.AsyncClient, job_id: str) -> list[tuple[str, dict]]:
    r = await c.get(f"/v1/jobs/{job_id}/events")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/event-stream")
    out = []
    for block in r.text.split("\n\n"):
        lines = dict(line.split(": ", 1) for line in block.splitlines() if line and not line.startswith(":"))
        if "event" in lines:
            out.append((lines["event"], json.loads(lines["data"])))
    return out


async def test_result_is_the_direct_generation_and_progress_streams(gateway_env, workers) -> None:
    [proc] = workers.start(1, STORYMOTION_TEST_PICK_DELAY_S="0.1")
    async with make_client() as c:
        req = {"story": story(4), "scene_name": "yard", "seed": 3}
        [jid_json] = await submit(c, {"request": {**req, "format": "json"}})
        events = await sse_events(c, jid_json)
        kinds = [k for k, _ in events]
        assert kinds[-1] == "complete" and "running" in kinds, kinds
        pcts = [e["progress_pct"] for _, e in events]
        assert pcts == sorted(pcts) and pcts[-1] == 100 and len(set(pcts)) >= 3, pcts
        [jid_bvh] = await submit(c, {"request": {**req, "format": "bvh"}})
        job = await wait_for(c, jid_bvh, FINAL)
        assert job["status"] == "complete" and job["attempts"] == 1
        assert job["report"]["nframes"] == 240 and job["report"]["sources"] and job["report"]["attribution"]
        timeline = job["report"]["timeline"]  # the segment times as generated, as in a direct 'done'
        assert timeline and timeline[0]["start_frame"] == 0 and timeline[-1]["stop_frame"] == 240
        # the same bytes as a direct generation (same stages, same seed)
        for jid, fmt in ((jid_json, "json"), (jid_bvh, "bvh")):
            got = await c.get(f"/v1/jobs/{jid}/result")
            direct = await c.post("/v1/generate", json={**req, "format": fmt})
            assert got.status_code == direct.status_code == 200
            assert got.content == direct.content, fmt
        assert got.headers["content-type"].startswith("application/x-bvh")
        listing = (await c.get("/v1/jobs", params={"status": "complete"})).json()
        assert {j["id"] for j in listing["jobs"]} == {jid_json, jid_bvh}
    # the worker ran both jobs in its own process: it never forks (torch must not be forked)
    children = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True).stdout.split()
    assert children == [] and proc.poll() is None


async def test_cancel_stops_a_running_job(gateway_env, workers) -> None:
    workers.start(1, STORYMOTION_TEST_PICK_DELAY_S="0.4")
    async with make_client() as c:
        [jid] = await submit(c, {"request": {"story": story(8), "scene_name": "yard"}})
        [queued] = await submit(c, {"request": {"story": story(1), "scene_name": "yard"}})
        running = await wait_for(c, jid, {"running"})
        assert running["attempts"] == 1
        # the second job waits behind it (one job per worker); cancel it while queued
        r = await c.delete(f"/v1/jobs/{queued}")
        assert r.status_code == 200 and r.json()["status"] == "cancelled" and r.json()["attempts"] == 0
        r = await c.delete(f"/v1/jobs/{jid}")
        assert r.status_code == 200 and r.json()["status"] == "cancelled" and r.json()["progress_pct"] < 100
        # deleted: gone for good, with its result
        for method, path in (("GET", f"/v1/jobs/{jid}"), ("DELETE", f"/v1/jobs/{jid}"),
                             ("GET", f"/v1/jobs/{jid}/result"), ("GET", f"/v1/jobs/{queued}")):
            assert (await c.request(method, path)).status_code == 404, (method, path)
        # the worker stops the cancelled job at once and is free for the next one
        t0 = time.monotonic()
        [nxt] = await submit(c, {"request": {"story": story(1), "scene_name": "yard"}})
        assert (await wait_for(c, nxt, FINAL, timeout=20))["status"] == "complete"
        assert time.monotonic() - t0 < 2.5  # not the 3.2 s the cancelled job had left
        assert (await c.get("/v1/jobs")).json()["total"] == 1
        # a finished job is deleted as it is (not 'cancelled'), and its result with it
        r = await c.delete(f"/v1/jobs/{nxt}")
        assert r.status_code == 200 and r.json()["status"] == "complete"
        assert (await c.get(f"/v1/jobs/{nxt}/result")).status_code == 404
        assert (await c.get("/v1/jobs")).json()["total"] == 0


async def test_results_expire_after_the_ttl(gateway_env, workers) -> None:
    gateway_env(result_ttl_s="2")
    workers.start(1, STORYMOTION_RESULT_TTL_S="2")
    async with make_client() as c:
        [jid] = await submit(c, {"request": {"story": story(1), "scene_name": "yard"}})
        job = await wait_for(c, jid, FINAL)
        assert job["status"] == "complete"
        assert abs(job["expires_at"] - job["finished_at"] - 2) < 0.01
        assert (await c.get(f"/v1/jobs/{jid}/result")).status_code == 200
        await asyncio.sleep(2.5)
        assert (await c.get(f"/v1/jobs/{jid}")).status_code == 404
        assert (await c.get(f"/v1/jobs/{jid}/result")).status_code == 404
        assert (await c.get("/v1/jobs")).json()["total"] == 0


async def test_sigkilled_worker_job_is_finished_by_another(gateway_env, workers) -> None:
    # job timeout 6 s: arq re-runs a dead worker's job 6 + 10 s after it started
    workers.start(2, STORYMOTION_TEST_PICK_DELAY_S="0.4")
    async with make_client() as c:
        [jid] = await submit(c, {"request": {"story": story(5), "scene_name": "yard", "idempotency_key": "kill-me"}})
        first = await wait_for(c, jid, {"running"})
        await asyncio.sleep(0.5)  # mid-job
        victim = workers.by_worker_id((await record(c, jid))["worker"])
        assert (await c.get(f"/v1/jobs/{jid}")).json()["status"] == "running"
        victim.send_signal(signal.SIGKILL)
        victim.wait(5)
        t_kill = time.monotonic()
        job = await wait_for(c, jid, FINAL, timeout=45)
        assert job["status"] == "complete", job
        assert job["attempts"] == 2 and job["started_at"] > first["started_at"]
        assert time.monotonic() - t_kill < 6 + 10 + 10
        assert workers.by_worker_id((await record(c, jid))["worker"]).pid != victim.pid
        got = await c.get(f"/v1/jobs/{jid}/result")
        direct = await c.post("/v1/generate", json={"story": story(5), "scene_name": "yard", "format": "json"})
        assert got.content == direct.content
        # resubmitting the key after the fact returns the same, finished job
        r = await c.post("/v1/jobs", json={"request": {"story": story(5), "scene_name": "yard",
                                                       "idempotency_key": "kill-me"}})
        assert r.json()["created"] == [False] and r.json()["jobs"][0]["status"] == "complete"


async def test_redis_killed_mid_batch_loses_no_accepted_job(gateway_env, workers, redis_server) -> None:
    workers.start(1, STORYMOTION_TEST_PICK_DELAY_S="0.1")
    async with make_client() as c:
        ids = await submit(c, {"batch": [{"story": story(2), "scene_name": "yard", "seed": i} for i in range(10)]})
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            done = (await c.get("/v1/jobs", params={"status": "complete"})).json()["jobs"]
            if len(done) >= 2:
                break
            await asyncio.sleep(0.05)
        assert len(done) < len(ids), "the batch finished before Redis could be killed"
        redis_server.kill()  # SIGKILL: only the AOF (fsync always) survives
        r = await c.post("/v1/jobs", json={"request": {"story": "He walks.", "scene_name": "yard"}})
        assert r.status_code == 503 and "Retry-After" in r.headers  # not accepted, so not owed
        # down longer than the job timeout (6 s): a job caught mid-run must go back to the queue
        await asyncio.sleep(7.0)
        redis_server.start()
        for jid in ids:
            job = await wait_for(c, jid, FINAL, timeout=60)
            assert job["status"] == "complete", job
        listing = (await c.get("/v1/jobs", params={"limit": 100})).json()
        assert listing["total"] == len(ids)
