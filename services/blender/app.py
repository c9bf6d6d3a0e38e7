"""The blender as an HTTP service (thin: every decision is in services.blender.domain).

    GET  /healthz              the process is up
    GET  /readyz               the database and checkpoints are loaded (503 until then)
    GET  /v1/blend/info        methods, maximum transition length, checkpoint (BlendInfo)
    WS   /v1/blend/stream      streaming clip references in, frames out (services/blender/stream_ws.py)
    POST /v1/blend             BlendRequest (clip references) -> binary frame chunks
    POST /v1/blend/frames      binary frame chunks (one per clip) ?method=&transition_frames=
                               -> binary frame chunks
Answers with frames use media type application/x-storymotion-frames (proto.v1.frames chunks
back to back, one per clip, in order). Every error is the one envelope of proto.v1.common.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import asynccontextmanager
from typing import Annotated

from fastapi import Depends, FastAPI, Query, Request
from fastapi.responses import StreamingResponse

from proto.v1.blend import FRAMES_MEDIA_TYPE, BlendInfo, BlendRequest, split_frame_chunks
from proto.v1.common import ErrorEnvelope
from proto.v1.errors import NotReady
from proto.v1.frames import FrameChunk, encode_frame_chunk
from runtime import stage_deadline
from runtime.stage_errors import error_response, install_error_handlers
from services.blender.domain import Blender, BlendError, CheckpointError, load_blender
from services.blender.settings import BlenderSettings

ERRORS: dict[int | str, dict] = {status: {"model": ErrorEnvelope} for status in (404, 409, 422, 503)}


def _stream(chunks: list[FrameChunk]) -> StreamingResponse:
    def body() -> Iterator[bytes]:
        for chunk in chunks:
            yield encode_frame_chunk(chunk)

    return StreamingResponse(
        body(), media_type=FRAMES_MEDIA_TYPE, headers={"X-Frames": str(sum(c.nframes for c in chunks))}
    )


def get_blender(request: Request) -> Blender:
    """The Blender loaded at start-up (a dependency, never a module global)."""
    b = request.app.state.blender
    if b is None:
        raise NotReady("the blender is still loading")
    return b


BlenderDep = Annotated[Blender, Depends(get_blender)]


def create_app(settings: BlenderSettings | None = None, blender: Blender | None = None) -> FastAPI:
    """The app; `blender` is loaded at start-up from settings unless one is given (tests)."""
    settings = settings or BlenderSettings()

    @asynccontextmanager
    async def lifespan(app: FastAPI):  # noqa: ANN202
        if app.state.blender is None:
            from motiondb import open_database

            try:
                app.state.blender = load_blender(open_database(settings.db_dir), settings)
            except CheckpointError as exc:
                app.state.load_error = str(exc)
                raise
        yield

    app = FastAPI(title="StoryMotion blender", version="1", lifespan=lifespan)
    app.state.blender = blender
    app.state.load_error = None

    install_error_handlers(app, stage="blender")
    stage_deadline.install(app)  # the gateway's deadline counts from arrival (proto.v1.deadline)

    @app.get("/healthz")
    def healthz() -> dict:
        return {"status": "ok"}

    @app.get("/readyz", responses=ERRORS)
    def readyz(request: Request):  # noqa: ANN202
        if request.app.state.blender is None:
            message = request.app.state.load_error or "the blender is still loading"
            return error_response(NotReady(message))
        return {"status": "ready"}

    @app.get("/v1/blend/info", response_model=BlendInfo)
    def info(b: BlenderDep) -> BlendInfo:
        return BlendInfo(
            db_version=b.db.version,
            methods=b.methods,
            default_method=settings.blender_default_method
            if settings.blender_default_method in b.methods
            else "interpolation",
            max_transition_frames=b.max_transition,
            njoints=b.db.skeleton.njoints,
            fps=b.db.fps,
            checkpoint=b.checkpoint_info,
        )

    @app.post("/v1/blend", responses={200: {"content": {FRAMES_MEDIA_TYPE: {}}}, **ERRORS})
    def blend(req: BlendRequest, b: BlenderDep) -> StreamingResponse:
        return _stream(b.blend_refs(req.segments, req.method, req.transition_frames))

    @app.post("/v1/blend/frames", responses={200: {"content": {FRAMES_MEDIA_TYPE: {}}}, **ERRORS})
    async def blend_frames(
        request: Request,
        b: BlenderDep,
        method: Annotated[str, Query(description="Transition generator.")] = "pmt",
        transition_frames: Annotated[int, Query(description="Frames per transition (30 fps).")] = 10,
    ) -> StreamingResponse:
        data = await request.body()
        try:
            chunks = split_frame_chunks(data)
        except ValueError as exc:
            raise BlendError(f"body is not binary frame chunks: {exc}", field="body") from exc
        if not chunks:
            raise BlendError("body holds no frame chunks (one per clip is needed)", field="body")
        clips = [
            (int(c.segment_ids[0]) if c.nframes else i, c.rotations, c.root_positions) for i, c in enumerate(chunks)
        ]
        return _stream(b.blend_frames(clips, method, transition_frames))

    # WS /v1/blend/stream: the distributed gateway streams segments in and frames out.
    from services.blender.stream_ws import install_blend_stream

    install_blend_stream(app)
    return app


def main() -> None:
    from runtime.service_auth import run_service

    settings = BlenderSettings()
    run_service("blender", lambda: create_app(settings), settings.blender_host, settings.blender_port)
