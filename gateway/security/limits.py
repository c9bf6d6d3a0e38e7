"""Size limits of requests (scene size, batch size, motion duration), as clear 4xx errors.

Request bytes are checked by the middleware before the body is parsed; everything else a
request can get wrong, these limits included, by gateway.validation.check_request (story
length, scene, blend method, plan, motion duration, output size), for generations and jobs.
The gateway's pipeline is built with its Limits (gateway.pipeline.factory.build_pipeline) and
checks every request it starts with them. This module is below the validation: it imports
neither gateway.validation nor the pipeline.
"""

from __future__ import annotations

from dataclasses import dataclass

from gateway.errors import GatewayError
from gateway.security.settings import SecuritySettings
from proto.v1.plan import Plan, Scene


@dataclass(frozen=True)
class Limits:
    max_request_bytes: int
    max_scene_locations: int
    max_scene_obstacles: int
    max_scene_vertices: int
    max_motion_s: float
    max_batch_jobs: int
    first_message_timeout_s: float = 10.0

    @classmethod
    def from_settings(cls, s: SecuritySettings) -> Limits:
        return cls(s.max_request_bytes, s.max_scene_locations, s.max_scene_obstacles, s.max_scene_vertices,
                   s.max_motion_s, s.max_batch_jobs, s.first_message_timeout_s)


def check_scene(scene: Scene | None, limits: Limits, field: str = "scene") -> None:
    if scene is None:
        return
    if len(scene.locations) > limits.max_scene_locations:
        raise GatewayError(f"the scene has {len(scene.locations)} locations; the limit is {limits.max_scene_locations}",
                           field=f"{field}.locations", status=413, type="scene_too_large")
    if len(scene.obstacles) > limits.max_scene_obstacles:
        raise GatewayError(f"the scene has {len(scene.obstacles)} obstacles; the limit is {limits.max_scene_obstacles}",
                           field=f"{field}.obstacles", status=413, type="scene_too_large")
    vertices = sum(len(getattr(o, "points", ())) for o in scene.obstacles)
    if vertices > limits.max_scene_vertices:
        raise GatewayError(f"the scene's obstacles have {vertices} vertices; the limit is {limits.max_scene_vertices}",
                           field=f"{field}.obstacles", status=413, type="scene_too_large")


def check_plan(plan: Plan, limits: Limits) -> None:
    if plan.duration_s > limits.max_motion_s:
        raise GatewayError(
            f"the story makes {plan.duration_s:.1f} s of motion; the limit is {limits.max_motion_s:g} s "
            "(split it into several jobs)", field="story", status=422, type="motion_too_long")


def check_batch(n: int, limits: Limits) -> None:
    if n > limits.max_batch_jobs:
        raise GatewayError(f"the batch has {n} jobs; the limit is {limits.max_batch_jobs}", field="batch",
                           status=413, type="batch_too_large")

