"""The web player's static files, served by the gateway.

    GET /                         -> gateway/web/index.html
    GET /static/{path}            -> gateway/web/static/{path} (the page's JS modules and CSS)
    GET /vendor/three/{path}      -> gateway/web/node_modules/three/{build,examples/jsm}/... (npm)
    GET /examples/stories.json    -> ["park", ...] (names of examples/stories/*.txt)
    GET /examples/stories/{name}  -> the story's text (text/plain)

three.js comes from npm (`scripts/setup-web.sh` runs `npm ci` in gateway/web); nothing is fetched
from outside at run time, so the page works offline once installed. Only files below the allowed
folders and with a known suffix are served; anything else is a 404 in the API's error envelope.
"""

from __future__ import annotations

import logging
from pathlib import Path

from fastapi import APIRouter
from fastapi.responses import FileResponse, JSONResponse, PlainTextResponse

from gateway.errors import NotFound, error_response

log = logging.getLogger("storymotion.gateway")
WEB_DIR = Path(__file__).resolve().parent.parent / "web"
EXAMPLES_DIR = Path(__file__).resolve().parents[2] / "examples"

MEDIA_TYPES = {
    ".html": "text/html; charset=utf-8",
    ".js": "text/javascript; charset=utf-8",
    ".css": "text/css; charset=utf-8",
    ".svg": "image/svg+xml",
    ".png": "image/png",
    ".json": "application/json",
}
# Sub-folders of the three package the page may import (ES modules only).
THREE_ALLOWED = ("build/", "examples/jsm/")


def _not_found(what: str, field: str | None = "path") -> JSONResponse:
    return error_response(NotFound(what, field=field))


def _safe_file(root: Path, rel: str) -> Path | None:
    """root/rel if it is a regular file below root with a served suffix, else None."""
    if not rel or "\x00" in rel or rel.startswith("/"):
        return None
    try:
        root = root.resolve()
        path = (root / rel).resolve()
    except (OSError, RuntimeError):
        return None
    if root not in path.parents or not path.is_file() or path.suffix not in MEDIA_TYPES:
        return None
    return path


def web_router(
    web_dir: Path | None = None,
    three_dir: Path | None = None,
    examples_dir: Path | None = None,
) -> APIRouter:
    """Routes serving the player from `web_dir` and three.js from `three_dir` (npm package root).

    web_dir: folder holding index.html and static/ (default gateway/web).
    three_dir: the installed `three` package (default web_dir/node_modules/three).
    examples_dir: the repository's examples/ folder (stories offered by the page).
    """
    web = (web_dir or WEB_DIR).resolve()
    three = (three_dir or web / "node_modules" / "three").resolve()
    examples = (examples_dir or EXAMPLES_DIR).resolve()
    if not (three / "build" / "three.module.js").is_file():
        log.warning("three.js is not installed at %s: the web player at / has no 3D view "
                    "(run scripts/setup-web.sh --no-browser, or make web)", three)
    router = APIRouter(tags=["web"])

    @router.get("/", include_in_schema=False)
    @router.get("/index.html", include_in_schema=False)
    def index() -> FileResponse:
        return FileResponse(web / "index.html", media_type=MEDIA_TYPES[".html"],
                            headers={"Cache-Control": "no-cache"})

    @router.get("/static/{path:path}", include_in_schema=False, response_model=None)
    def static(path: str) -> FileResponse | JSONResponse:
        found = _safe_file(web / "static", path)
        if found is None:
            return _not_found(f"no such file in the web player: static/{path}")
        return FileResponse(found, media_type=MEDIA_TYPES[found.suffix],
                            headers={"Cache-Control": "no-cache"})

    @router.get("/vendor/three/{path:path}", include_in_schema=False, response_model=None)
    def vendor_three(path: str) -> FileResponse | JSONResponse:
        found = _safe_file(three, path) if path.startswith(THREE_ALLOWED) else None
        if found is None:
            hint = "" if three.is_dir() else " (three.js is not installed: run scripts/setup-web.sh)"
            return _not_found(f"no such three.js module: {path}{hint}")
        return FileResponse(found, media_type=MEDIA_TYPES[found.suffix],
                            headers={"Cache-Control": "max-age=3600"})

    @router.get("/examples/stories.json", include_in_schema=False)
    def story_names() -> list[str]:
        folder = examples / "stories"
        return sorted(p.stem for p in folder.glob("*.txt")) if folder.is_dir() else []

    @router.get("/examples/stories/{name}", include_in_schema=False, response_model=None)
    def story_text(name: str) -> PlainTextResponse | JSONResponse:
        stem = name.removesuffix(".txt")
        path = examples / "stories" / f"{stem}.txt"
        if not stem.replace("-", "").replace("_", "").isalnum() or not path.is_file():
            return _not_found(f"no example story named {name!r}", field="name")
        return PlainTextResponse(path.read_text(encoding="utf-8"))

    return router


__all__ = ["web_router", "WEB_DIR"]
