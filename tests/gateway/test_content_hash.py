"""A result's content hash covers every version that changes its frames (database, blender and
retrieval models) and, for a timed plan handed in (the evaluation's paper paths), that plan; a
previous result of another retrieval model is a stale 409."""

from __future__ import annotations

import pytest

from gateway.errors import GatewayError
from gateway.pipeline.edits import check_previous, content_hash, model_version, result_identity
from gateway.pipeline.factory import build_pipeline
from gateway.settings import GatewaySettings
from gateway.validation import resolve_scene
from proto.v1.gateway import GenerateRequest
from proto.v1.plan import Plan, Segment
from tests.gateway.test_plan_input import game_plan


@pytest.fixture()
def pipeline(real_stages, motion_db):  # a fresh one: model_version is cached per pipeline
    return build_pipeline(GatewaySettings(gateway_mode="embedded"), real_stages, motion_db)


def test_the_retrieval_model_version_is_in_the_hash_and_a_stale_one_is_a_409(pipeline, monkeypatch) -> None:
    matcher = pipeline.stages.retrieval.matcher
    assert len(matcher.model_version) == 16 and matcher.model_version in model_version(pipeline)
    request = GenerateRequest.model_validate({"plan": game_plan(), "scene_name": "park"})
    scene = resolve_scene(pipeline, request)
    before = content_hash(pipeline, request, scene)
    # the same server after a retrieval model change (another autoencoder, other matching weights)
    monkeypatch.setattr(type(pipeline.stages.retrieval), "model_version", lambda self: "another-model")
    del pipeline._model_version
    assert content_hash(pipeline, request, scene) != before
    edit = GenerateRequest.model_validate({"plan": game_plan(), "scene_name": "park",
                                           "previous": {"plan": game_plan(), "seed": 0, "content_hash": before}})
    with pytest.raises(GatewayError) as stale:
        check_previous(pipeline, edit, scene)
    assert stale.value.status == 409 and stale.value.field == "previous.content_hash"


def walk(x: float) -> Plan:
    """A timed plan as the evaluation hands one in (paper_paths.path_plan's fields)."""
    path = [[x * k / 60, 0.0] for k in range(61)]
    seg = Segment(index=0, text="walk", kind="locomotion", action="walk", gait="walk", start_s=0.0, end_s=2.0,
                  path=path, facing=[90.0] * 61, duration_source="path", speed_mps=x / 2.0)
    return Plan(scene="eval-line", duration_s=2.0, backend="rules", start_position=[0.0, 0.0], start_facing=90.0,
                segments=[seg])


def test_a_handed_in_plan_on_the_real_scene_is_in_the_hash(pipeline) -> None:
    from evaluation.render import PLAN_STORY

    # the evaluation's request: a stand-in story, the open floor (no scene named), its own plan
    request = GenerateRequest(story=PLAN_STORY, seed=0)
    a, b = result_identity(pipeline, request, walk(1.0)), result_identity(pipeline, request, walk(1.5))
    assert a.content_hash and b.content_hash and a.content_hash != b.content_hash
    assert result_identity(pipeline, request, walk(1.0)).content_hash == a.content_hash
