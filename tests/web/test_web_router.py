"""The web router serves the page, its modules and three.js from npm, and nothing else."""

from __future__ import annotations

from pathlib import Path

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from gateway.routes.web import web_router

THREE = Path(__file__).resolve().parents[2] / "gateway" / "web" / "node_modules" / "three"


@pytest.fixture(scope="module")
def client() -> TestClient:
    app = FastAPI()
    app.include_router(web_router())
    return TestClient(app)


def test_index_is_the_player_with_an_import_map(client: TestClient) -> None:
    r = client.get("/")
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("text/html")
    assert '"three": "./vendor/three/build/three.module.js"' in r.text
    assert 'src="static/js/main.js"' in r.text


def test_modules_are_served_as_javascript(client: TestClient) -> None:
    for name in ("main.js", "api.js", "fk.js", "motion.js", "view2d.js", "view3d.js", "timeline.js", "bvhfile.js"):
        r = client.get(f"/static/js/{name}")
        assert r.status_code == 200, name
        assert r.headers["content-type"].startswith("text/javascript")
    assert client.get("/static/style.css").headers["content-type"].startswith("text/css")


@pytest.mark.skipif(not THREE.is_dir(), reason="three.js not installed (scripts/setup-web.sh)")
def test_three_is_served_from_node_modules(client: TestClient) -> None:
    for path in ("build/three.module.js", "build/three.core.js", "examples/jsm/loaders/BVHLoader.js",
                 "examples/jsm/controls/OrbitControls.js"):
        r = client.get(f"/vendor/three/{path}")
        assert r.status_code == 200, path
        assert r.text == (THREE / path).read_text()
    # only the ES module folders: not the package manifest or the CommonJS build's neighbours
    assert client.get("/vendor/three/package.json").status_code == 404


@pytest.mark.parametrize(
    "path",
    [
        "/static/%2e%2e/index.html",
        "/static/%2e%2e/%2e%2e/routes/web.py",
        "/static/js/../../../routes/web.py",
        "/static/nope.js",
        "/vendor/three/build/../../../package.json",
        "/vendor/three/examples/jsm/../../package.json",
        "/static/js",
    ],
)
def test_nothing_outside_the_allowed_folders(client: TestClient, path: str) -> None:
    # (a client may normalise literal "..": then the request misses the router, still a 404)
    r = client.get(path)
    assert r.status_code == 404
    assert "APIRouter" not in r.text and '"version"' not in r.text
    if "%2e" in path or path.endswith(("nope.js", "/js")):
        assert r.json()["error"]["type"] == "not_found"


def test_example_stories(client: TestClient) -> None:
    names = client.get("/examples/stories.json").json()
    assert isinstance(names, list)
    for name in names:
        r = client.get(f"/examples/stories/{name}")
        assert r.status_code == 200 and r.text.strip()
    assert client.get("/examples/stories/..%2F..%2Fpyproject").status_code == 404
    assert client.get("/examples/stories/no-such-story").json()["error"]["field"] == "name"


def test_missing_three_says_how_to_install(tmp_path: Path) -> None:
    app = FastAPI()
    app.include_router(web_router(three_dir=tmp_path / "missing"))
    r = TestClient(app).get("/vendor/three/build/three.module.js")
    assert r.status_code == 404
    assert "setup-web.sh" in r.json()["error"]["message"]
