"""GET /v1/rigs (the rigs the server holds) and GET /v1/character.glb (a character to draw)."""

from __future__ import annotations

import logging
from typing import Annotated

from fastapi import APIRouter, Query, Response
from starlette.concurrency import run_in_threadpool

from gateway.encoders.glb import rig_body
from gateway.errors import ERROR_RESPONSES, NotFound
from gateway.routes.deps import PipelineDep
from motioncore import CANONICAL_FPS
from motioncore.glb import motion_to_glb
from motioncore.rig import RetargetError, Rig
from proto.v1.rig import RIG_NAME_PATTERN, RigInfo

log = logging.getLogger("storymotion.gateway")
router = APIRouter(prefix="/v1", tags=["meta"])


@router.get("/rigs", response_model=list[RigInfo], operation_id="list_rigs")
async def rigs(pipeline: PipelineDep) -> list[RigInfo]:
    """The rigs a generation can be retargeted to by name (`rig: {"name": ...}`); a file in the
    rigs folder that is no usable rig is left out (and logged)."""
    def infos() -> list[RigInfo]:
        out: list[RigInfo] = []
        source = pipeline.db.rig
        if source is None:
            return out
        for name in pipeline.rigs.names():
            try:
                out.append(pipeline.rigs.info(source, name))
            except (ValueError, RetargetError) as exc:
                log.warning("rig %s in %s is left out: %s", name, pipeline.rigs.folder, exc)
        return out

    return await run_in_threadpool(infos)


@router.get(
    "/character.glb",
    response_class=Response,
    operation_id="get_character_glb",
    responses={200: {"description": "GLB: the skeleton in its rest pose with its skinned body, no animation.",
                     "content": {"model/gltf-binary": {"schema": {"type": "string", "format": "binary"}}}},
               404: ERROR_RESPONSES[404]},
)
async def character(
    pipeline: PipelineDep,
    rig: Annotated[str | None, Query(max_length=64, pattern=RIG_NAME_PATTERN,
                                     description="A rig of GET /v1/rigs; default the database skeleton.")] = None,
) -> Response:
    """The character the web player draws: bones named as the skeleton's joints (the frames'
    rotations set them), a body mesh skinned to them, the data's attribution in the asset."""
    def build() -> bytes:
        if rig is None:
            target = pipeline.db.rig or Rig.identity_rest(pipeline.db.skeleton)
        else:
            try:
                target = pipeline.rigs.get(rig)[0]
            except KeyError:
                raise NotFound(f"no rig named {rig!r}; known rigs: {', '.join(pipeline.rigs.names()) or 'none'}",
                               field="rig") from None
        empty = target.rest_rotations[None, :0].reshape(0, target.skeleton.njoints, 4)
        return motion_to_glb(target, empty, empty[:, 0, :3], CANONICAL_FPS, mesh=rig_body(target),
                             copyright=pipeline.db.attribution)

    body = await run_in_threadpool(build)
    return Response(body, media_type="model/gltf-binary", headers={"Cache-Control": "max-age=300"})
