"""The web player in headless Chromium against the real gateway app (gateway.app.create_app).

Two set-ups, the same checks (generate the example story examples/stories/park.txt in
examples/scenes/park.json, wait for every frame, the character moves along the plan, the error
display for an unknown location, a screenshot in test-artifacts/web/):

- `stubbed`: the real gateway (routes, WebSocket encoder, error handling, scene store) and the
  real scheduler; retrieval and blender replaced by small stand-ins whose root follows the plan
  exactly (fast, no models): it checks the page against the gateway's real wire format.
- `full`: the real pipeline in process (database, retrieval, blender), as `storymotion serve`
  runs it. Skipped, with the reason, when the motion database or the stages' artifacts are not
  built on this machine.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np
import pytest

from tests.web.conftest import REPO, ServerThread
from tests.web.player import STATE, deviation_from_plan, generate, open_player, plan_position_at

STORY = (REPO / "examples" / "stories" / "park.txt").read_text().strip()


class RecordingScheduler:
    """The real scheduler, remembering its last plan (the stand-in blender follows it)."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.last = None

    def plan(self, *args, **kwargs):
        self.last = self.inner.plan(*args, **kwargs)
        return self.last


class PlanFollowingBlender:
    """Frames whose hips follow S(t) of the last plan exactly, standing, facing the plan's way."""

    def __init__(self, scheduler: RecordingScheduler, njoints: int) -> None:
        self.scheduler = scheduler
        self.njoints = njoints

    def blend_stream(self, segments: Iterable, method: str = "pmt", transition_frames: int = 10) -> Iterator:
        from motioncore.rotations import yaw_quat
        from proto.v1.frames import FrameChunk

        plan = self.scheduler.last.model_dump()
        start = 0
        for seg in segments:
            n = seg.clip.stop - seg.clip.start
            ground = np.array([plan_position_at(plan, (start + k) / 30.0) for k in range(n)])
            root = np.stack([ground[:, 0], np.full(n, 0.95), ground[:, 1]], axis=1).astype(np.float32)
            heading = np.degrees(np.arctan2(*np.gradient(ground, axis=0).T)) if n > 1 else np.zeros(n)
            rot = np.tile(np.array([1, 0, 0, 0], np.float32), (n, self.njoints, 1))
            rot[:, 0] = yaw_quat(np.nan_to_num(heading))
            yield FrameChunk(start, 30.0, root, rot, np.full(n, seg.segment_index, np.int32))
            start += n


def stubbed_app():
    from gateway.app import create_app
    from gateway.pipeline.inprocess import InProcessBlender, InProcessRetrieval, InProcessScheduler
    from gateway.pipeline.orchestrator import Pipeline
    from gateway.pipeline.stages import Stages
    from gateway.scenes import SceneStore
    from gateway.settings import GatewaySettings
    from services.scheduler.domain import Scheduler
    from services.scheduler.settings import SchedulerSettings
    from tests.gateway.fakes import SKELETON, FakeMatcher, fake_db

    settings = GatewaySettings()
    scheduler = RecordingScheduler(Scheduler(SchedulerSettings()))
    stages = Stages(InProcessScheduler(scheduler), InProcessRetrieval(FakeMatcher()),
                    InProcessBlender(PlanFollowingBlender(scheduler, len(SKELETON.parents))))
    pipeline = Pipeline(stages, fake_db(), settings, SceneStore.from_dir(settings.scenes_dir))
    return create_app(settings, pipeline=pipeline)


def require_full() -> bool:
    """CI sets STORYMOTION_WEB_REQUIRE_FULL (.ci/run): there the full pipeline must build, and no
    test falls back to the stubbed server; only a database that is not there at all is a skip."""
    return os.environ.get("STORYMOTION_WEB_REQUIRE_FULL", "").lower() in ("1", "true", "yes")


def full_app():
    """The embedded pipeline, built here so a missing artifact is a skip with its reason."""
    from gateway.app import create_app
    from gateway.pipeline.factory import build_pipeline
    from gateway.settings import GatewaySettings

    settings = GatewaySettings()
    if not (Path(settings.db_dir) / "meta.json").is_file():
        pytest.skip(f"motion database not built at {settings.db_dir} (make db)")
    try:
        pipeline = build_pipeline(settings)
    except (FileNotFoundError, OSError, ImportError) as exc:
        if require_full():
            raise
        pytest.skip(f"the pipeline's artifacts are not built or do not import: {exc}")
    return create_app(settings, pipeline=pipeline)


def blend_method(kind: str) -> str:
    """pmt when its checkpoint is trained, else a classical baseline (the full pipeline serves both)."""
    if kind == "stubbed":
        return "pmt"
    from services.blender.settings import BlenderSettings

    return "pmt" if (BlenderSettings().blender_checkpoint_dir / "pmt.pt").is_file() else "inertialization"


@pytest.fixture(scope="module")
def servers() -> Iterator:
    """kind -> a running server of that kind, each built once per module (the full one loads models)."""
    cache: dict[str, ServerThread] = {}
    with contextlib.ExitStack() as stack:

        def get(kind: str) -> ServerThread:
            if kind not in cache:
                app = stubbed_app() if kind == "stubbed" else full_app()
                cache[kind] = stack.enter_context(ServerThread(app))
            return cache[kind]

        yield get


@pytest.fixture(params=["stubbed", "full"])
def gateway(request, servers) -> tuple[str, ServerThread]:
    return request.param, servers(request.param)


@pytest.fixture()
def best_gateway(servers) -> tuple[str, ServerThread]:
    """The full pipeline where it is built, else (outside CI: see require_full) the stubbed one."""
    if require_full():
        return "full", servers("full")
    try:
        return "full", servers("full")
    except pytest.skip.Exception:
        return "stubbed", servers("stubbed")


def test_example_story_plays_along_the_plan(page, gateway, artifacts_dir: Path) -> None:
    kind, server = gateway
    state = open_player(page, server.url)
    assert state["view3d"], f"3D view failed: {state['view3dError']}"
    # the example story comes from the page's own list (examples/stories), the scene from the API
    page.select_option("#story-example", "park")
    page.wait_for_function("document.getElementById('story').value.includes('fountain')")
    assert page.input_value("#story") == STORY
    state = generate(page, STORY, timeout_ms=120_000 if kind == "full" else 30_000, blend=blend_method(kind))
    assert state["lastError"] is None, state["lastError"]
    assert state["done"] and state["complete"]
    assert state["framesReceived"] == state["nframes"] > 30 * 20  # the story lasts > 20 s

    dev = deviation_from_plan(page)
    plan = dev["plan"]
    assert plan["scene"] == "park" and len(plan["segments"]) >= 8
    locations = {s["location"] for s in plan["segments"]}
    assert {"fountain", "oak tree", "bench", "pond", "gate"} <= locations
    assert dev["planned_m"] > 30
    if kind == "stubbed":
        assert dev["max_m"] < 0.02, dev["max_m"]
    else:
        # What the page shows is what the gateway made: its mean distance to S(t) of the plan
        # as generated (the done message's, which the page draws) is the gateway's own
        # trajectory_error_m. And the character does go along the plan: it starts at the
        # plan's start, covers the planned distance, stays near S(t) and ends where it should.
        metrics = page.evaluate("window.storymotion.metrics")
        summary = {k: v for k, v in dev.items() if k not in ("plan", "roots")} | {"metrics": metrics}
        assert dev["mean_m"] == pytest.approx(metrics["trajectory_error_m"], rel=0.05, abs=0.05), summary
        assert dev["start_error_m"] < 0.5, summary
        assert dev["walked_m"] > 0.6 * dev["planned_m"], summary
        assert dev["median_m"] < 0.3 and dev["end_error_m"] < 0.4, summary  # of a 30 m x 30 m park
    # picks fill the timeline; the segment playing is highlighted
    assert page.locator("#timeline .tl-seg").count() == len(plan["segments"])
    captions = page.locator("#timeline .tl-caption").all_inner_texts()
    assert all(c.startswith("“") for c in captions), captions
    # paused first: while playing, the segment can change between two reads of the page
    page.evaluate("window.storymotion.pause()")
    target = page.evaluate("Math.round(window.storymotion.nframes * 0.35)")
    t = target / plan["fps"]
    last = len(plan["segments"]) - 1
    expected = next(i for i, s in enumerate(plan["segments"]) if s["start_s"] <= t < s["end_s"] or i == last)
    page.evaluate(f"window.storymotion.seek({target})")
    # the views redraw on the next animation frame: wait for the highlight to reach the segment
    page.wait_for_function(
        f"() => window.storymotion.segment === {expected}"
        f" && document.querySelector('#timeline .tl-seg.active')?.dataset.index === '{expected}'"
    )
    page.wait_for_timeout(300)  # let the views draw the paused frame
    page.screenshot(path=str(artifacts_dir / f"player-gateway-{kind}.png"))

    # the page's FK (fk.js) agrees with motioncore's on the skeleton of GET /v1/skeleton
    check_page_fk_against_motioncore(page, server.url, [0, page.evaluate("window.storymotion.currentFrame")])


def check_page_fk_against_motioncore(page, base_url: str, frames: list[int]) -> None:
    import httpx

    from motioncore.skeleton import Skeleton, forward_kinematics

    msg = httpx.get(base_url + "v1/skeleton", timeout=10).json()
    skeleton = Skeleton(tuple(msg["joint_names"]), tuple(msg["parents"]), np.asarray(msg["offsets_m"]),
                        {int(k): np.asarray(v) for k, v in msg["end_sites_m"].items()})
    assert page.evaluate("window.storymotion.skeleton.names") == msg["joint_names"]
    njoints = len(msg["joint_names"])
    for k in frames:
        frame = page.evaluate(f"window.storymotion.frame({k})")
        expected, _ = forward_kinematics(skeleton, np.asarray(frame["rotations"]), np.asarray(frame["root"]))
        got = np.asarray(page.evaluate(f"window.storymotion.jointPositions({k})")).reshape(-1, 3)
        assert got[:njoints] == pytest.approx(expected, abs=1e-4), k
        assert np.isfinite(got).all()


def test_unknown_location_is_shown_next_to_the_story(page, servers) -> None:
    server = servers("stubbed")  # the real scheduler raises it, in either set-up
    open_player(page, server.url)
    state = generate(page, "He walks to the moon and waves.")
    assert state["status"] == "error"
    err = state["lastError"]
    assert err["target"] == "story" and err["field"] == "story", err
    text = page.inner_text("#story-error")
    assert "Unknown location" in text and "moon" in text
    assert page.locator("#story-error").is_visible()
    assert not page.locator("#generate-error").is_visible()
    assert page.evaluate(STATE)["framesReceived"] == 0


def test_api_key_errors_are_shown_next_to_the_key_field(page, monkeypatch) -> None:
    """A gateway with API keys: the page asks for one, then uses it on HTTP and the WebSocket."""
    key = "storymotion_web-test-key-0123456789"
    monkeypatch.setenv("STORYMOTION_API_KEYS", f"web={key}")
    with ServerThread(stubbed_app()) as server:
        page.goto(server.url)
        page.wait_for_selector("#apikey-error:not([hidden])")
        assert "API key is required" in page.inner_text("#apikey-error")
        assert page.evaluate("document.getElementById('connection').open")

        page.fill("#api-key", key)
        page.dispatch_event("#api-key", "change")
        page.wait_for_function("window.storymotion.scene && window.storymotion.scene.name === 'park'")
        assert not page.locator("#apikey-error").is_visible()
        state = generate(page, "He walks to the bench.")
        assert state["done"] and state["framesReceived"] == state["nframes"]
        # Download JSON: POST /v1/generate format=json with the key as a Bearer header
        with page.expect_download() as info:
            page.click("#download-json")
        result = json.loads(Path(info.value.path()).read_text())
        assert result["nframes"] == len(result["frames"]) == state["nframes"]
        assert result["plan"] == page.evaluate("window.storymotion.plan")

        # a wrong key on the WebSocket: the gateway's refusal arrives as an in-band error message
        page.evaluate("document.getElementById('api-key').value = 'storymotion_wrong'")
        page.dispatch_event("#api-key", "change")
        page.wait_for_selector("#apikey-error:not([hidden])")
        page.click("#generate")
        page.wait_for_function("window.storymotion.status === 'error'")
        err = page.evaluate("window.storymotion.lastError")
        assert err["target"] == "apikey" and err["type"] == "unauthorized", err
        assert "unknown API key" in page.inner_text("#apikey-error")


def test_downloaded_bvh_dropped_back_plays_the_same_motion(page, best_gateway, tmp_path: Path) -> None:
    """Download BVH (the gateway's encoder), drop it on the page (three's BVHLoader): same poses."""
    kind, server = best_gateway
    open_player(page, server.url)
    story = "He walks to the bench and waves."
    state = generate(page, story, timeout_ms=120_000 if kind == "full" else 30_000, blend=blend_method(kind))
    assert state["done"], state["lastError"]
    n = state["nframes"]
    probe = [0, n // 3, n - 1]
    names = page.evaluate("window.storymotion.skeleton.names")
    streamed = {k: page.evaluate(f"window.storymotion.jointPositions({k})") for k in probe}
    with page.expect_download(timeout=120_000) as info:
        page.click("#download-bvh")
    path = tmp_path / "result.bvh"
    info.value.save_as(path)
    text = path.read_text()
    assert text.startswith("HIERARCHY") and f"Frames: {n}" in text

    page.evaluate(
        """text => {
          const dt = new DataTransfer();
          dt.items.add(new File([text], 'result.bvh'));
          document.dispatchEvent(new DragEvent('drop', {dataTransfer: dt, bubbles: true, cancelable: true}));
        }""",
        text,
    )
    page.wait_for_function("window.storymotion.status === 'file'", timeout=20_000)
    assert page.evaluate("window.storymotion.nframes") == n
    dropped_names = page.evaluate("window.storymotion.skeleton.names")
    assert set(names) <= set(dropped_names)
    for k in probe:
        dropped = page.evaluate(f"window.storymotion.jointPositions({k})")
        for j, name in enumerate(names):
            d = dropped_names.index(name)
            assert dropped[3 * d:3 * d + 3] == pytest.approx(streamed[k][3 * j:3 * j + 3], abs=5e-3), (k, name)


def test_a_scene_written_on_the_page_is_sent_inline(page, servers) -> None:
    """Edit the scene JSON: the request carries it inline, and the plan uses the new location."""
    server = servers("stubbed")
    open_player(page, server.url)
    page.evaluate(
        """() => {
          const scene = JSON.parse(document.getElementById('scene-json').value);
          scene.name = 'park-with-a-moon';
          scene.locations.push({name: 'moon', aliases: [], position: [12, -12], facing: null});
          document.getElementById('scene-json').value = JSON.stringify(scene, null, 2);
        }"""
    )
    page.fill("#story", "He walks to the moon.")
    page.click("#generate")
    page.wait_for_function("window.storymotion.done || window.storymotion.status === 'error'", timeout=30_000)
    assert page.evaluate("window.storymotion.lastError") is None
    plan = page.evaluate("window.storymotion.plan")
    assert plan["scene"] == "park-with-a-moon"
    assert plan["segments"][-1]["path"][-1] == pytest.approx([12, -12], abs=0.3)
    assert page.evaluate("window.storymotion.scene.name") == "park-with-a-moon"  # the views draw it
