"""GET /v1/skeleton, GET /v1/scenes, GET /v1/scenes/{name}."""

from __future__ import annotations

from fastapi import APIRouter

from gateway.errors import ERROR_RESPONSES, NotFound
from gateway.routes.deps import PipelineDep
from proto.v1.common import SkeletonMessage
from proto.v1.plan import Scene

router = APIRouter(prefix="/v1", tags=["meta"])


@router.get("/skeleton", response_model=SkeletonMessage, operation_id="get_skeleton")
async def skeleton(pipeline: PipelineDep) -> SkeletonMessage:
    """The skeleton every frame animates (joint order of `rotations`)."""
    return pipeline.db.skeleton_message()


@router.get("/scenes", response_model=list[str], operation_id="list_scenes")
async def scenes(pipeline: PipelineDep) -> list[str]:
    """Names of the scenes the server holds."""
    return pipeline.scenes.names()


@router.get("/scenes/{name}", response_model=Scene, operation_id="get_scene", responses={404: ERROR_RESPONSES[404]})
async def scene(name: str, pipeline: PipelineDep) -> Scene:
    try:
        return pipeline.scenes.get(name)
    except KeyError:
        raise NotFound(
            f"no scene named {name!r}; known scenes: {', '.join(pipeline.scenes.names()) or 'none'}", field="name"
        ) from None
