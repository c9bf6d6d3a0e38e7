"""A job in the GLB format, run by a real `storymotion worker` on a real Redis: its result is
the bytes of the direct generation, served as model/gltf-binary."""

from __future__ import annotations

from tests.jobs.conftest import make_client, story, wait_for
from tests.jobs.test_worker import FINAL, submit


async def test_a_glb_job_is_the_direct_generation(gateway_env, workers) -> None:
    workers.start(1)
    async with make_client() as c:
        req = {"story": story(2), "scene_name": "yard", "seed": 3, "format": "glb"}
        [jid] = await submit(c, {"request": req})
        job = await wait_for(c, jid, FINAL)
        assert job["status"] == "complete" and job["format"] == "glb", job
        got = await c.get(f"/v1/jobs/{jid}/result")
        direct = await c.post("/v1/generate", json=req)
        assert got.status_code == direct.status_code == 200
        assert got.content[:4] == b"glTF" and got.content == direct.content
        assert got.headers["content-type"] == "model/gltf-binary"
        assert f'filename="{jid}.glb"' in got.headers["content-disposition"]
