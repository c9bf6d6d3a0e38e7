"""POST /v1/generate: story + scene in, motion streamed out in the requested format."""

from __future__ import annotations

import anyio
from fastapi import APIRouter, Request
from fastapi.responses import StreamingResponse
from starlette.concurrency import run_in_threadpool

from gateway.encoders.cast import encoder_for
from gateway.errors import ERROR_RESPONSES
from gateway.formats import get_format, openapi_content
from gateway.routes.deps import PipelineDep
from gateway.routes.streaming import drive
from gateway.security.budget import key_of, start_within_budget
from proto.v1.gateway import GenerateRequest, GenerateResult, PlanMessage

router = APIRouter(prefix="/v1", tags=["generate"])


@router.post(
    "/generate",
    response_class=StreamingResponse,
    operation_id="generate",
    responses={
        200: {
            "description": "The motion, streamed in `format` (see the media types).",
            "content": openapi_content(),
            "model": GenerateResult,
        },
        **{k: v for k, v in ERROR_RESPONSES.items() if k in (404, 409, 413, 422, 502, 503)},
    },
    openapi_extra={"x-stream-message": PlanMessage.__name__},
)
async def generate(request: GenerateRequest, pipeline: PipelineDep, http: Request) -> StreamingResponse:
    """Plan, match and blend; frames leave while later segments are still being matched.

    Errors in the request (bad field, unknown scene, story the scheduler rejects, output too
    large) and stages that are down are answered before the stream starts, with the error envelope.
    A story with several characters is generated whole first (every character, checked frame by
    frame against the others), then sent: format json gives a CastResult, the streams a
    CastMessage first and `character` on every message, glb a skeleton per character; bvh and
    binary (one skeleton) a 422 naming `format`.
    """
    generation, lease = await run_in_threadpool(
        start_within_budget, pipeline, request, getattr(http.app.state, "output_budget", None), key_of(http))
    fmt = get_format(request.format)
    headers = {"X-StoryMotion-Frames": str(generation.nframes), "X-StoryMotion-Fps": f"{generation.fps:g}"}
    if fmt.file:
        headers["Content-Disposition"] = f'inline; filename="storymotion{fmt.suffix}"'
    rate = getattr(http.app.state, "stream_rate", None)
    pace = rate.pacer(key_of(http)) if rate is not None and fmt.stream else None
    return GenerationResponse(
        generation, drive(generation, encoder_for(generation, fmt), pace), media_type=fmt.media_type, headers=headers,
        lease=lease
    )


class GenerationResponse(StreamingResponse):
    """A streaming response that closes its generation however the response ends.

    drive() closes it when the body is consumed or cancelled mid-way; this also covers a client
    that left before the first body chunk was pulled (an async generator never started has no
    `finally` to run).
    """

    def __init__(self, generation, *args, lease=None, **kwargs) -> None:  # noqa: ANN001, ANN002, ANN003
        super().__init__(*args, **kwargs)
        self.generation = generation
        self.lease = lease  # gateway.security.budget.Lease: the key's output budget, released at the end

    async def __call__(self, scope, receive, send) -> None:  # noqa: ANN001
        try:
            await super().__call__(scope, receive, send)
        finally:
            if self.lease is not None:
                self.lease.release()
            with anyio.CancelScope(shield=True):
                await anyio.to_thread.run_sync(self.generation.close)
