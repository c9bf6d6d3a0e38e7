"""The web player draws the character as a skinned body (the gateway's GLB, GET
/v1/character.glb, through three.js's GLTFLoader), the skeleton on request, retargets to a rig
the gateway holds, and downloads GLB.

The body's bones must stand where the page's own FK (fk.js) puts the joints, frame by frame,
on the database skeleton and on the rig. Stubbed (no models) and full pipeline, as in
test_player_gateway; a screenshot of each in test-artifacts/web/.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from motioncore.glb import glb_motion
from tests.web.player import generate, open_player
from tests.web.test_player_gateway import blend_method, servers  # noqa: F401 - the module's server fixture


def _wait_character(page) -> dict:
    page.wait_for_function("window.storymotion.character.loaded || window.storymotion.character.error",
                           timeout=20_000)
    return page.evaluate("window.storymotion.character")


def _body_follows_fk(page, frames: list[int]) -> None:
    page.evaluate("window.storymotion.pause()")
    for k in frames:
        page.evaluate(f"window.storymotion.seek({k})")
        page.wait_for_function(f"window.storymotion.currentFrame === {k}")
        page.wait_for_timeout(100)  # a drawn frame poses the body
        assert page.evaluate("window.storymotion.character.shown")
        body = np.asarray(page.evaluate("window.storymotion.characterJointPositions()")).reshape(-1, 3)
        fk = np.asarray(page.evaluate(f"window.storymotion.jointPositions({k})")).reshape(-1, 3)[: len(body)]
        assert np.abs(body - fk).max() < 1e-3, k


@pytest.mark.parametrize("kind", ["stubbed", "full"])
def test_the_character_is_a_skinned_body_that_follows_the_frames(page, servers, kind, artifacts_dir) -> None:  # noqa: F811
    server = servers(kind)
    open_player(page, server.url)
    assert _wait_character(page)["loaded"], page.console_messages
    state = generate(page, "He walks to the bench and waves.", timeout_ms=120_000 if kind == "full" else 30_000,
                     blend=blend_method(kind))
    assert state["done"], state["lastError"]
    n = state["nframes"]
    _body_follows_fk(page, [0, n // 2, n - 1])
    page.screenshot(path=str(artifacts_dir / f"player-body-{kind}.png"))
    # the skeleton on request, drawn over the body
    page.check("#show-skeleton")
    page.wait_for_timeout(100)
    assert page.evaluate("window.storymotion.character.shown")
    page.screenshot(path=str(artifacts_dir / f"player-body-skeleton-{kind}.png"))


def test_a_rig_of_the_gateway_is_drawn_and_downloaded_as_glb(page, servers, tmp_path: Path, artifacts_dir) -> None:  # noqa: F811
    server = servers("full")
    open_player(page, server.url)
    _wait_character(page)
    assert page.evaluate("[...document.getElementById('rig').options].map(o => o.value)") == ["", "mannequin"]
    page.select_option("#rig", "mannequin")
    page.wait_for_function("window.storymotion.character.loaded")
    state = generate(page, "He walks to the bench.", timeout_ms=120_000, blend=blend_method("full"))
    assert state["done"], state["lastError"]
    names = page.evaluate("window.storymotion.skeleton.names")
    assert names[0] == "mixamorig:Hips"
    _body_follows_fk(page, [0, state["nframes"] // 2])
    page.screenshot(path=str(artifacts_dir / "player-body-mannequin.png"))
    with page.expect_download(timeout=120_000) as info:
        page.click("#download-glb")
    path = tmp_path / "result.glb"
    info.value.save_as(path)
    rig, motion = glb_motion(path.read_bytes())
    assert list(rig.skeleton.joint_names) == names and motion.nframes == state["nframes"]
    frame = page.evaluate("window.storymotion.frame(10)")
    assert motion.root_positions[10] == pytest.approx(frame["root"], abs=1e-3)
