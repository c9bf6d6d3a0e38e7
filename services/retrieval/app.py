"""The retrieval service over HTTP: a thin FastAPI layer over services.retrieval.domain.

Routes:
    POST /v1/match                   MatchRequest -> NDJSON stream of Pick, one per line,
                                     each sent as soon as it is matched (a failure after the
                                     first line arrives as one InBandError line); the
                                     first pick is made within the gateway's deadline
                                     (proto.v1.deadline), else 503 deadline_exceeded
    GET  /v1/clips/{clip_id}/frames  frames of a clip reference, binary (proto.v1.frames)
    GET  /v1/vocabulary              distinct captions
    GET  /healthz                    the process is up
    GET  /readyz                     200 once the indexes are loaded, 503 before
Every 4xx/5xx body is the one error envelope of proto.v1.errors (runtime/stage_errors.py).
"""

from __future__ import annotations

import json
import logging
import threading
from collections.abc import AsyncIterator, Iterator
from contextlib import asynccontextmanager
from typing import Annotated

import numpy as np
from fastapi import Depends, FastAPI, Query, Request
from fastapi.responses import JSONResponse, Response, StreamingResponse
from starlette.concurrency import run_in_threadpool

from motioncore import budget
from proto.v1.common import ErrorEnvelope
from proto.v1.errors import InBandError, NotFound, NotReady, StageError, stage_error
from proto.v1.frames import FrameChunk, encode_frame_chunk
from proto.v1.retrieval import MatchRequest, Pick, Readiness, Vocabulary
from runtime import stage_deadline
from runtime.stage_deadline import request_deadline
from runtime.stage_errors import error_response, install_error_handlers
from services.retrieval.domain import MotionMatcher
from services.retrieval.settings import RetrievalSettings

log = logging.getLogger("storymotion.retrieval.app")
ERRORS: dict[int | str, dict] = {code: {"model": ErrorEnvelope} for code in (400, 404, 422, 503)}


def get_matcher(request: Request) -> MotionMatcher:
    matcher = getattr(request.app.state, "matcher", None)
    if matcher is None:
        error = getattr(request.app.state, "load_error", None)
        raise NotReady(f"the retrieval index is {'not loaded: ' + error if error else 'still loading'}")
    return matcher


Matcher = Annotated[MotionMatcher, Depends(get_matcher)]
Deadline = Annotated[float | None, Depends(request_deadline)]  # the gateway's, proto.v1.deadline


def _next_within(picks: Iterator[Pick], end: float | None) -> Pick | None:
    """The next pick (None at the end), made within the deadline `end` (None: none)."""
    with budget.until(end):
        return next(picks, None)


def create_app(settings: RetrievalSettings | None = None, matcher: MotionMatcher | None = None) -> FastAPI:
    """The app; without `matcher` it opens the database and loads one in the background."""
    settings = settings or RetrievalSettings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        app.state.matcher = matcher
        app.state.load_error = None
        if matcher is None:

            def load() -> None:
                try:
                    from motiondb import open_database
                    from services.retrieval.domain import load_matcher

                    app.state.matcher = load_matcher(open_database(settings.db_dir), settings)
                except Exception as exc:  # reported by /readyz
                    log.exception("loading the retrieval index failed")
                    app.state.load_error = str(exc)

            threading.Thread(target=load, name="retrieval-load", daemon=True).start()
        yield

    app = FastAPI(title="StoryMotion retrieval", version="1", lifespan=lifespan, responses=ERRORS)

    install_error_handlers(app, stage="retrieval")
    stage_deadline.install(app)  # the gateway's deadline counts from arrival (proto.v1.deadline)

    @app.get("/healthz", response_model=Readiness)
    def healthz(request: Request) -> Readiness:
        return Readiness(status="ok")

    @app.get("/readyz", response_model=Readiness)
    def readyz(request: Request) -> Response:
        m = getattr(request.app.state, "matcher", None)
        if m is None:
            error = getattr(request.app.state, "load_error", None)
            message = (
                f"the retrieval index failed to load: {error}" if error else "the retrieval index is still loading"
            )
            return error_response(NotReady(message))
        body = Readiness(status="ok", db_version=m.db.version, frames=m.indexes["locomotion"].nvectors)
        return JSONResponse(content=body.model_dump())

    @app.get("/v1/vocabulary", response_model=Vocabulary)
    def vocabulary(m: Matcher) -> Vocabulary:
        return Vocabulary(db_version=m.db.version, captions=m.vocabulary(),
                          model_version=getattr(m, "model_version", None))  # a stand-in matcher has none

    @app.post(
        "/v1/match",
        response_class=StreamingResponse,
        responses={200: {"content": {"application/x-ndjson": {}}, "description": "One Pick per line."}},
    )
    async def match(body: MatchRequest, request: Request, m: Matcher, end: Deadline) -> StreamingResponse:
        # The gateway's deadline bounds the work before the first pick (validating the plan,
        # making that pick), as in the embedded shape; the picks after it stream unbounded.
        with budget.until(end):
            budget.check("matching the plan")
            extra: dict = {"exclude": body.exclude} if body.exclude else {}  # stand-ins (tests) need not know it
            picks = m.match_plan(body.plan, seed=body.seed, start=body.start, **extra)  # validates; PlanError -> 422
        first = True

        async def lines() -> AsyncIterator[bytes]:
            nonlocal first
            while True:
                if await request.is_disconnected():
                    picks.close()
                    return
                try:
                    pick = await run_in_threadpool(_next_within, picks, end if first else None)
                    first = False
                except Exception as exc:  # noqa: BLE001 - after the 200 header: one in-band line (stage_error logs a bug)
                    yield (InBandError.of(stage_error(exc, "retrieval")).model_dump_json() + "\n").encode()
                    return
                if pick is None:
                    return
                yield (pick.model_dump_json() + "\n").encode()

        return StreamingResponse(lines(), media_type="application/x-ndjson")

    @app.get(
        "/v1/clips/{clip_id}/frames",
        response_class=Response,
        responses={200: {"content": {"application/octet-stream": {}}, "description": "proto.v1.frames chunk."}},
    )
    def clip_frames(
        clip_id: int,
        m: Matcher,
        start: Annotated[int, Query(ge=0, description="First frame, relative to the clip.")] = 0,
        stop: Annotated[int | None, Query(gt=0, description="One past the last frame; default: clip end.")] = None,
        rotation_deg: Annotated[float, Query(allow_inf_nan=False, description="Ground rotation, degrees.")] = 0.0,
        tx: Annotated[float, Query(allow_inf_nan=False, description="Ground translation x, metres.")] = 0.0,
        tz: Annotated[float, Query(allow_inf_nan=False, description="Ground translation z, metres.")] = 0.0,
    ) -> Response:
        from motiondb.database import clip_ref_motion

        if not 0 <= clip_id < m.db.nclips:
            raise NotFound(f"unknown clip id {clip_id}; the database holds clips 0..{m.db.nclips - 1}", "clip_id")
        nframes = m.db.clips[clip_id].nframes
        stop = nframes if stop is None else stop
        if not start < stop <= nframes:
            raise StageError(
                f"frame range [{start}, {stop}) outside clip {clip_id} of {nframes} frames",
                "stop" if stop > nframes else "start",
            )
        motion = clip_ref_motion(m.db, clip_id, start, stop, rotation_deg, (tx, tz))
        chunk = FrameChunk(
            0,
            m.db.fps,
            motion.root_positions.astype(np.float32),
            motion.rotations.astype(np.float32),
            np.zeros(stop - start, dtype=np.int32),
        )
        return Response(
            encode_frame_chunk(chunk),
            media_type="application/octet-stream",
            headers={
                "X-Db-Version": m.db.version,
                "X-Clip": json.dumps({"clip_id": clip_id, "start": start, "stop": stop}),
            },
        )

    return app
