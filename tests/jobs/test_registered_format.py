"""A batch job in a format registered only in the format registry (gateway/formats.py): it is
accepted, run, stored under its name and served with the entry's media type and file name."""

from __future__ import annotations

import asyncio

import pytest

from gateway.formats import get_format
from gateway.jobs.settings import JobsSettings
from gateway.jobs.worker import WorkerState, run_job
from gateway.security.limits import Limits
from gateway.security.settings import SecuritySettings
from tests.gateway.fakes import fake_pipeline
from tests.gateway.test_output_formats import registered_toy_format
from tests.jobs.conftest import make_client, story


@pytest.fixture()
def toy_format():
    with registered_toy_format() as fmt:
        yield fmt


def test_a_job_stores_and_serves_a_registered_format(gateway_env, toy_format) -> None:
    async def scenario() -> None:
        async with make_client() as c:
            req = {"story": story(2), "scene_name": "yard", "format": "roots_csv"}
            r = await c.post("/v1/jobs", json={"request": req})
            assert r.status_code == 202, r.text
            jid = r.json()["jobs"][0]["id"]
            svc = await c._transport.app.state.jobs.service()  # type: ignore[attr-defined]
            # the worker, in this process (a `storymotion worker` would not have the toy registered)
            state = WorkerState(fake_pipeline(), svc.store, JobsSettings(), Limits.from_settings(SecuritySettings()),
                                "test-worker")
            assert await run_job({"state": state, "job_try": 1}, jid) == "complete"
            job = (await c.get(f"/v1/jobs/{jid}")).json()
            assert job["format"] == "roots_csv", job
            got = await c.get(f"/v1/jobs/{jid}/result")
            direct = await c.post("/v1/generate", json=req)
            assert got.status_code == direct.status_code == 200
            assert got.content == direct.content and got.content.startswith(b"frames,")
            assert got.headers["content-type"].startswith("text/csv")
            assert f'filename="{jid}.csv"' in got.headers["content-disposition"]
            assert get_format(job["format"]) is toy_format

    asyncio.run(scenario())
