"""A tiny stand-in for the gateway, speaking the public API contract (proto/v1/gateway.py).

It serves the real web player (gateway/routes/web.py) and streams a straight walk from the
scene's start to the first location the story names, in chunks with short pauses so the page
really plays while frames arrive. The stories "... the moon ..." (unknown location) and
"... RATE LIMIT ..." (429-style error) exercise the page's error display. Messages are built
with the proto models, so a contract change breaks this fake too.
"""

from __future__ import annotations

import asyncio
import json
import math
from pathlib import Path

from fastapi import FastAPI, WebSocket, WebSocketDisconnect
from fastapi.responses import JSONResponse, PlainTextResponse, Response

from gateway.routes.web import web_router
from proto.v1.common import ClipRef, SkeletonMessage
from proto.v1.gateway import DoneMessage, Frame, FramesMessage, GenerateRequest, Metrics, PickMessage, PlanMessage
from proto.v1.plan import Plan, Scene, Segment
from proto.v1.retrieval import Pick

SCENES = Path(__file__).resolve().parents[2] / "examples" / "scenes"
FPS = 30.0
SPEED_MPS = 1.4
CHUNK = 15

# A small humanoid: hips, spine, head, two legs (metres, parent frame; Y up, facing +Z).
SKELETON = SkeletonMessage(
    joint_names=["Hips", "Spine", "Head", "LeftUpLeg", "LeftLeg", "RightUpLeg", "RightLeg"],
    parents=[-1, 0, 1, 0, 3, 0, 5],
    offsets_m=[[0, 0, 0], [0, 0.25, 0], [0, 0.45, 0], [0.1, 0, 0], [0, -0.45, 0], [-0.1, 0, 0], [0, -0.45, 0]],
    end_sites_m={2: [0, 0.2, 0], 4: [0, -0.45, 0.05], 6: [0, -0.45, 0.05]},
)


def load_scene(name: str) -> Scene:
    return Scene.model_validate_json((SCENES / f"{name}.json").read_text())


def error(type_: str, message: str, field: str | None, status: int) -> JSONResponse:
    return JSONResponse({"error": {"type": type_, "message": message, "field": field}}, status_code=status)


class FakeError(Exception):
    def __init__(self, type_: str, message: str, field: str | None, status: int) -> None:
        super().__init__(message)
        self.body = {"type": type_, "message": message, "field": field}
        self.status = status


def plan_for(req: GenerateRequest) -> tuple[Plan, list[Frame]]:
    scene = req.scene or load_scene(req.scene_name or "park")
    story = req.story.lower()
    if "moon" in story:
        raise FakeError("unknown_location", "Unknown location 'moon'. Known locations: "
                        + ", ".join(loc.name for loc in scene.locations) + ".", "story", 422)
    if "rate limit" in story:
        raise FakeError("rate_limited", "Too many generations from this client. Try again in 7 s.", None, 429)
    target = next((loc for loc in scene.locations if loc.name in story), scene.locations[0])
    (x0, z0), (x1, z1) = scene.start.position, target.position
    dist = math.hypot(x1 - x0, z1 - z0)
    n = max(2, round(dist / SPEED_MPS * FPS))
    path = [[x0 + (x1 - x0) * i / n, z0 + (z1 - z0) * i / n] for i in range(n + 1)]
    facing = math.degrees(math.atan2(x1 - x0, z1 - z0))
    walk = Segment(index=0, text="walk", kind="locomotion", action="walk", gait="walk", start_s=0.0,
                   end_s=n / FPS, location=target.name, path=path, facing=[facing] * len(path),
                   speed_mps=SPEED_MPS, duration_source="path", source=req.story[:80])
    wave = Segment(index=1, text="wave with the right hand", kind="action", action="wave-right-hand",
                   start_s=n / FPS, end_s=n / FPS + 1.0, location=target.name, path=[path[-1]],
                   facing=[facing], duration_source="default")
    plan = Plan(scene=scene.name, duration_s=wave.end_s, backend=req.backend, start_position=[x0, z0],
                start_facing=scene.start.facing, segments=[walk, wave], warnings=["fake gateway: no real motion"])
    half = math.radians(facing) / 2
    yaw = [math.cos(half), 0.0, math.sin(half), 0.0]
    ident = [1.0, 0.0, 0.0, 0.0]
    frames = []
    total = n + 30 + 1
    for k in range(total):
        x, z = path[min(k, n)]
        swing = 0.4 * math.sin(k / FPS * 2 * math.pi * 1.8) if k <= n else 0.0
        leg = [math.cos(swing / 2), math.sin(swing / 2), 0.0, 0.0]
        leg2 = [math.cos(-swing / 2), math.sin(-swing / 2), 0.0, 0.0]
        rotations = [yaw, ident, ident, leg, ident, leg2, ident]
        frames.append(Frame(frame=k, t=k / FPS, root=[x, 0.9, z], rotations=rotations, segment=0 if k < n else 1))
    return plan, frames


def bvh_text(frames: list[Frame]) -> str:
    lines = ["HIERARCHY", "ROOT Hips", "{", "  OFFSET 0 0 0",
             "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
             "  JOINT Spine", "  {", "    OFFSET 0 0.25 0", "    CHANNELS 3 Zrotation Xrotation Yrotation",
             "    End Site", "    {", "      OFFSET 0 0.6 0", "    }", "  }", "}",
             "MOTION", f"Frames: {len(frames)}", f"Frame Time: {1 / FPS:.6f}"]
    for f in frames:
        w, _, y, _ = f.rotations[0]
        yaw_deg = math.degrees(2 * math.atan2(y, w))
        lines.append(f"{f.root[0]:.4f} {f.root[1]:.4f} {f.root[2]:.4f} 0 0 {yaw_deg:.3f} 0 0 0")
    return "\n".join(lines) + "\n"


def character_glb() -> bytes:
    import numpy as np

    from motioncore.body_mesh import body_mesh
    from motioncore.glb import motion_to_glb
    from motioncore.rig import Rig
    from motioncore.skeleton import Skeleton

    rig = Rig.identity_rest(Skeleton(tuple(SKELETON.joint_names), tuple(SKELETON.parents),
                                     np.asarray(SKELETON.offsets_m, dtype=float)), np.array([0.0, 0.95, 0.0]))
    return motion_to_glb(rig, np.zeros((0, len(SKELETON.parents), 4)), np.zeros((0, 3)), FPS, mesh=body_mesh(rig))


def create_fake_app(chunk_delay_s: float = 0.03) -> FastAPI:
    app = FastAPI(title="fake StoryMotion gateway (tests)")
    app.include_router(web_router())

    @app.get("/v1/scenes")
    def scenes() -> list[str]:
        return sorted(p.stem for p in SCENES.glob("*.json"))

    @app.get("/v1/scenes/{name}", response_model=None)
    def scene(name: str) -> dict | JSONResponse:
        if not (SCENES / f"{name}.json").is_file():
            return error("not_found", f"No scene named '{name}'.", "scene_name", 404)
        return load_scene(name).model_dump()

    @app.get("/v1/rigs")
    def rigs() -> list[dict]:
        return []  # the database skeleton only

    @app.get("/v1/character.glb")
    def character() -> Response:  # the skeleton in its zero pose with a body (motioncore's writer)
        return Response(character_glb(), media_type="model/gltf-binary")

    @app.post("/v1/generate", response_model=None)
    def generate(req: GenerateRequest) -> PlainTextResponse | JSONResponse:
        try:
            plan, frames = plan_for(req)
        except FakeError as exc:
            return JSONResponse({"error": exc.body}, status_code=exc.status,
                                headers={"Retry-After": "7"} if exc.status == 429 else {})
        if req.format == "bvh":
            return PlainTextResponse(bvh_text(frames), media_type="application/x-bvh")
        return JSONResponse({"plan": plan.model_dump(), "skeleton": SKELETON.model_dump(), "nframes": len(frames),
                             "fps": FPS, "frames": [f.model_dump() for f in frames]})

    @app.websocket("/v1/stream")
    async def stream(ws: WebSocket) -> None:
        await ws.accept()
        try:
            req = GenerateRequest.model_validate_json(await ws.receive_text())
            plan, frames = plan_for(req)
        except FakeError as exc:
            await ws.send_text(json.dumps({"type": "error", "error": exc.body}))
            await ws.close()
            return
        except ValueError as exc:
            await ws.send_text(json.dumps({"type": "error", "error": {"type": "validation_error",
                                                                      "message": str(exc), "field": None}}))
            await ws.close()
            return
        try:
            plan_msg = PlanMessage(plan=plan, skeleton=SKELETON, nframes=len(frames), fps=FPS)
            await ws.send_text(plan_msg.model_dump_json())
            seg1_start = round(plan.segments[1].start_s * FPS)
            for i, seg in enumerate(plan.segments):
                start = 0 if i == 0 else seg1_start
                stop = seg1_start if i == 0 else len(frames)
                ref = ClipRef(db_version="fake", clip_id=i, start=0, stop=max(1, stop - start))
                pick = Pick(segment_index=i, clip=ref, output_start_frame=start, caption=f"a person {seg.text}s"
                            if i == 0 else "a person waves", similarity=0.8, feature_cost=0.1,
                            warnings=[] if i == 0 else ["fake: style not found, used normal"])
                await ws.send_text(PickMessage(pick=pick).model_dump_json())
                for k in range(start, stop, CHUNK):
                    await ws.send_text(FramesMessage(frames=frames[k:min(k + CHUNK, stop)]).model_dump_json())
                    await asyncio.sleep(chunk_delay_s)
            metrics = Metrics(trajectory_error_m=0.0, foot_sliding_mps=0.0, physics_error_m=0.0)
            await ws.send_text(DoneMessage(metrics=metrics, sources=[], attribution="fake data").model_dump_json())
            await ws.close()
        except WebSocketDisconnect:
            return

    return app
