"""The web player in headless Chromium against a fake gateway (tests/web/fake_gateway.py):
streaming playback, transport controls, error display, BVH download and BVH drop."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.web.conftest import ServerThread
from tests.web.fake_gateway import create_fake_app
from tests.web.player import STATE, deviation_from_plan, generate, open_player


@pytest.fixture(scope="module")
def server() -> Iterator[ServerThread]:
    with ServerThread(create_fake_app()) as srv:
        yield srv


def test_generate_streams_and_plays_along_the_plan(page, server, artifacts_dir: Path) -> None:
    requested: list[str] = []
    page.on("request", lambda r: requested.append(r.url))
    state = open_player(page, server.url)
    assert state["view3d"], f"3D view failed: {state['view3dError']}"
    scenes = page.eval_on_selector_all("#scene-select option", "os => os.map(o => o.value)")
    assert "park" in scenes
    state = generate(page, "Walk to the bench and wave.")
    assert state["lastError"] is None
    assert state["done"] and state["complete"]
    assert state["framesReceived"] == state["nframes"] == 366
    dev = deviation_from_plan(page)
    assert dev["median_m"] < 1e-3 and dev["end_error_m"] < 1e-3
    # timeline: one block per segment with the caption the pick matched, and the warning
    blocks = page.locator("#timeline .tl-seg")
    assert blocks.count() == 2
    assert "a person walks" in blocks.nth(0).inner_text()
    assert "style not found" in blocks.nth(1).inner_text()
    # it plays: the frame advances and the segment of the current frame is highlighted
    page.evaluate("window.storymotion.seek(0); window.storymotion.play()")
    page.wait_for_function("window.storymotion.currentFrame > 10", timeout=10_000)
    assert page.locator("#timeline .tl-seg.active").count() == 1
    page.screenshot(path=str(artifacts_dir / "player-fake.png"))
    bad = [m for m in page.console_messages if m.startswith(("error", "pageerror"))]
    assert not bad, bad
    # works offline: everything the page loads comes from the gateway (three.js included)
    ws = server.url.replace("http://", "ws://")
    outside = [u for u in requested if not u.startswith((server.url, ws, "data:", "blob:"))]
    assert not outside, outside
    assert any(u.endswith("/vendor/three/build/three.module.js") for u in requested)


def test_transport_pause_scrub_speed(page, server) -> None:
    open_player(page, server.url)
    generate(page, "Walk to the fountain.")
    page.click("#play")  # pause
    assert page.evaluate("window.storymotion.playing") is False
    frame = page.evaluate("window.storymotion.currentFrame")
    time.sleep(0.3)
    assert page.evaluate("window.storymotion.currentFrame") == frame
    page.locator("#scrub").fill("100")
    assert page.evaluate("window.storymotion.currentFrame") == 100
    page.wait_for_function("document.getElementById('time').textContent.includes('frame 101 /')")
    # the segment block seeks to the segment's start
    page.locator("#timeline .tl-seg").nth(1).click()
    start = page.evaluate("Math.round(window.storymotion.plan.segments[1].start_s * 30)")
    assert page.evaluate("window.storymotion.currentFrame") == start
    # keys: arrows step one frame (shift: one second) and pause; space plays
    page.click("#view2d")
    page.keyboard.press("ArrowRight")
    assert page.evaluate("window.storymotion.currentFrame") == start + 1
    page.keyboard.press("Shift+ArrowLeft")
    assert page.evaluate("window.storymotion.currentFrame") == start + 1 - 30
    page.keyboard.press("Space")
    assert page.evaluate("window.storymotion.playing") is True
    page.keyboard.press("Space")
    page.select_option("#speed", "4")
    assert page.evaluate("window.storymotion.speed") == 4
    page.evaluate("window.storymotion.seek(0)")
    page.click("#play")
    page.wait_for_function("window.storymotion.currentFrame > 60", timeout=10_000)
    page.select_option("#camera", "orbit")
    page.locator("#loop").uncheck()
    page.evaluate(f"window.storymotion.seek({page.evaluate('window.storymotion.nframes') - 5})")
    page.wait_for_function("!window.storymotion.playing", timeout=10_000)  # stops at the end


def test_errors_appear_next_to_the_field_they_concern(page, server) -> None:
    open_player(page, server.url)
    state = generate(page, "Walk to the moon.")
    assert state["status"] == "error"
    assert state["lastError"]["target"] == "story" and state["lastError"]["type"] == "unknown_location"
    story_error = page.locator("#story-error")
    assert story_error.is_visible() and "Unknown location 'moon'" in story_error.inner_text()
    assert page.get_attribute("#story", "aria-invalid") == "true"
    assert not page.locator("#generate-error").is_visible()

    state = generate(page, "Hit the RATE LIMIT.")
    assert state["lastError"]["target"] == "generate"
    gen_error = page.locator("#generate-error")
    assert gen_error.is_visible() and "Too many requests" in gen_error.inner_text()
    assert not story_error.is_visible()  # the old error is cleared

    page.fill("#story", "")
    page.click("#generate")
    assert "Write a story first" in page.inner_text("#story-error")

    page.fill("#story", "Walk to the bench.")
    page.locator("#scene-json").evaluate("el => { el.value = '{ not json'; }")
    page.click("#generate")
    assert page.locator("#scene-error").is_visible()
    assert "does not parse" in page.inner_text("#scene-error")

    # the same errors on the HTTP path (downloads): status + envelope, Retry-After
    page.locator("#scene-json").evaluate("el => { el.value = ''; }")
    page.fill("#story", "Hit the RATE LIMIT.")
    page.click("#download-bvh")
    page.wait_for_selector("#download-error:not([hidden])")
    assert "Too many requests" in page.inner_text("#download-error")
    assert "7 s" in page.inner_text("#download-error")


def test_download_bvh_then_drop_it_back(page, server, tmp_path: Path) -> None:
    open_player(page, server.url)
    page.fill("#story", "Walk to the gate.")
    with page.expect_download() as info:
        page.click("#download-bvh")
    target = tmp_path / info.value.suggested_filename
    info.value.save_as(target)
    text = target.read_text()
    assert target.suffix == ".bvh" and text.startswith("HIERARCHY")
    nframes = int(text.split("Frames:")[1].split()[0])
    last = [float(v) for v in text.strip().splitlines()[-1].split()[:3]]

    # drop it onto the page: BVHLoader parses it, the player plays it
    page.evaluate(
        """text => {
          const dt = new DataTransfer();
          dt.items.add(new File([text], 'walk.bvh', {type: 'text/plain'}));
          document.dispatchEvent(new DragEvent('drop', {dataTransfer: dt, bubbles: true, cancelable: true}));
        }""",
        text,
    )
    page.wait_for_function("window.storymotion.status === 'file'", timeout=10_000)
    state = page.evaluate(STATE)
    assert state["nframes"] == nframes and state["complete"] and state["playing"]
    roots = page.evaluate("window.storymotion.rootPositions()")
    assert roots[-1] == pytest.approx(last, abs=1e-3)
    assert page.evaluate("window.storymotion.skeleton.names") == ["Hips", "Spine"]
    assert "walk.bvh" in page.inner_text("#status")

    page.evaluate("window.storymotion.playBvhText('HIERARCHY\\nnonsense', 'bad.bvh')")
    page.wait_for_selector("#drop-error:not([hidden])")
    assert "bad.bvh" in page.inner_text("#drop-error")



def test_plays_while_frames_arrive_and_stop_ends_the_stream(page) -> None:
    """Frames play as they arrive (never past the last one received); Stop closes the stream."""
    with ServerThread(create_fake_app(chunk_delay_s=0.12)) as slow:  # 25 chunks: ~3 s of streaming
        open_player(page, slow.url)
        page.fill("#story", "Walk to the bench.")
        page.click("#generate")
        page.wait_for_function("window.storymotion.currentFrame >= 5", timeout=10_000)
        s = page.evaluate("({f: storymotion.currentFrame, r: storymotion.framesReceived, c: storymotion.complete})")
        assert not s["c"] and s["f"] < s["r"], s
        assert "Receiving frames" in page.inner_text("#status")
        page.click("#stop")
        received = page.evaluate("window.storymotion.framesReceived")
        page.wait_for_timeout(500)
        assert page.evaluate("window.storymotion.framesReceived") == received < 366
        assert page.evaluate("window.storymotion.lastError") is None
        assert page.inner_text("#status") == "Stopped"
        assert page.is_enabled("#generate") and not page.is_enabled("#stop")


def test_dropped_bandai_file_plays_like_motioncore_reads_it(page, server, bandai1_files) -> None:
    """A real mocap file (centimetres, position channels on every joint): the page, through
    three's BVHLoader, puts every joint where motioncore's reader (Blender's rule) does."""
    import numpy as np

    from motioncore.bvh import bvh_to_motion, read_bvh
    from motioncore.skeleton import motion_positions

    path = min(bandai1_files[:40], key=lambda p: p.stat().st_size)
    text = path.read_text()
    motion = bvh_to_motion(read_bvh(text))
    expected = motion_positions(motion)  # (T, J, 3) metres
    open_player(page, server.url)
    page.evaluate(
        """text => {
          const dt = new DataTransfer();
          dt.items.add(new File([text], 'mocap.bvh'));
          document.dispatchEvent(new DragEvent('drop', {dataTransfer: dt, bubbles: true, cancelable: true}));
        }""",
        text,
    )
    page.wait_for_function("window.storymotion.status === 'file'", timeout=20_000)
    page.evaluate("window.storymotion.pause()")
    assert page.evaluate("window.storymotion.nframes") == expected.shape[0]
    names = page.evaluate("window.storymotion.skeleton.names")
    for k in (0, expected.shape[0] // 2, expected.shape[0] - 1):
        got = np.asarray(page.evaluate(f"window.storymotion.jointPositions({k})")).reshape(-1, 3)
        for j, name in enumerate(motion.skeleton.joint_names):
            # (motioncore keeps the first frame's channel offsets; the page reads every frame's)
            assert got[names.index(name)] == pytest.approx(expected[k, j], abs=0.01), (k, name)


def test_an_obstacle_kind_the_player_does_not_know_is_left_out_and_named(page, server) -> None:
    """A kind registered on the server after this player was written must not stop the views:
    the known obstacles are drawn, the unknown kind is named, the gateway's answer is shown."""
    open_player(page, server.url)
    scene = page.evaluate("window.storymotion.scene")
    known = len(scene["obstacles"])
    scene["obstacles"].append({"kind": "capsule", "a": [1.0, 1.0], "b": [2.0, 1.5], "radius": 0.3})
    page.locator("#scene-json").evaluate("(el, text) => { el.value = text; }", json.dumps(scene))  # a folded editor
    page.fill("#story", "Walk to the bench.")
    page.click("#generate")
    page.wait_for_function("window.storymotion.done || window.storymotion.status === 'error'", timeout=30_000)
    assert page.evaluate("window.storymotion.undrawnObstacleKinds") == ["capsule"]
    assert page.evaluate("window.storymotion.scene.obstacles.length") == known + 1  # the edited scene is drawn
    assert any(m.startswith("warning") and "capsule" in m for m in page.console_messages), page.console_messages
    bad = [m for m in page.console_messages if m.startswith(("error", "pageerror"))]
    assert not bad, bad
    # this (fake) gateway does not know the kind either: what is shown is its 422, not a script error
    error = page.evaluate("window.storymotion.lastError")
    assert error["type"] == "validation_error" and "capsule" in error["message"], error
