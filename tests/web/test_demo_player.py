"""`make demo` leaves a working web player: it installs three.js (npm) as
`make test` does, and the player then shows its 3D view in Chromium; a gateway without
three.js says so when it starts instead of serving a page with no 3D view."""

from __future__ import annotations

import logging
import subprocess
from pathlib import Path

import pytest

from tests.web.conftest import REPO, ServerThread
from tests.web.player import open_player


def test_make_demo_installs_the_player() -> None:
    plan = subprocess.run(["make", "-n", "demo"], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert plan.returncode == 0, plan.stderr
    steps = plan.stdout
    assert "setup-web.sh --no-browser" in steps, steps
    assert steps.index("setup-web.sh") < steps.index("scripts/demo.sh"), steps


def test_a_gateway_without_three_says_so(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    from gateway.routes.web import web_router

    with caplog.at_level(logging.WARNING, logger="storymotion.gateway"):
        web_router(REPO / "gateway" / "web", three_dir=tmp_path / "no-three")
    assert "scripts/setup-web.sh" in caplog.text and "3D view" in caplog.text


def test_the_player_shows_its_3d_view(page, artifacts_dir: Path) -> None:
    from tests.web.test_player_gateway import stubbed_app

    with ServerThread(stubbed_app()) as server:
        state = open_player(page, server.url)
        page.wait_for_function("window.storymotion.view3d !== null || window.storymotion.view3dError", timeout=20_000)
        state = page.evaluate("() => ({ok: !!window.storymotion.view3d, error: window.storymotion.view3dError})")
        page.screenshot(path=str(artifacts_dir / "demo-player-3d.png"))
    assert state["ok"] and not state["error"], (state, page.console_messages)  # type: ignore[attr-defined]
