"""A start pose given to Pipeline.start reaches retrieval, in process and over HTTP."""

from __future__ import annotations

import json

import httpx

from gateway.pipeline.http import HttpRetrieval
from gateway.settings import GatewaySettings
from proto.v1.gateway import GenerateRequest
from proto.v1.retrieval import StartPose
from tests.gateway.fakes import SCENE, FakeMatcher, FakeScheduler, fake_pipeline


class StartRecordingMatcher(FakeMatcher):
    def __init__(self) -> None:
        super().__init__()
        self.starts: list[StartPose | None] = []

    def match_plan(self, plan, *, seed=0, start=None):
        self.starts.append(start)
        return super().match_plan(plan, seed=seed, start=start)


def test_pipeline_start_hands_the_start_pose_to_retrieval() -> None:
    matcher = StartRecordingMatcher()
    pipeline = fake_pipeline(matcher)
    request = GenerateRequest(story="Walk.", scene_name="yard")
    pose = StartPose(clip_id=3, frame=12)
    for start in (pose, None):
        with pipeline.start(request, start=start) as generation:
            kinds = [kind for kind, _ in generation.events()]
        assert kinds[-1] == "done"
    assert matcher.starts == [pose, None]


def test_http_retrieval_sends_the_start_pose() -> None:
    bodies = []

    def handler(request: httpx.Request) -> httpx.Response:
        bodies.append(json.loads(request.content))
        return httpx.Response(200, content=b"", headers={"content-type": "application/x-ndjson"})

    client = HttpRetrieval("http://retrieval", GatewaySettings(), transport=httpx.MockTransport(handler))
    plan = FakeScheduler().plan("Walk.", SCENE)
    client.match(plan, 2, StartPose(clip_id=7, frame=30)).close()
    client.match(plan, 2).close()
    assert [b["start"] for b in bodies] == [{"clip_id": 7, "frame": 30}, None]
    assert [b["seed"] for b in bodies] == [2, 2]
