"""The wire protocol: every field documented, binary frames round-trip, bad chunks rejected."""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import numpy as np
import pytest
from pydantic import BaseModel

import proto.v1
from proto.v1 import FrameChunk, decode_frame_chunk, encode_frame_chunk


def wire_models() -> list[type[BaseModel]]:
    models = []
    for info in pkgutil.iter_modules(proto.v1.__path__):
        module = importlib.import_module(f"proto.v1.{info.name}")
        for _, obj in inspect.getmembers(module, inspect.isclass):
            if issubclass(obj, BaseModel) and obj.__module__ == module.__name__:
                models.append(obj)
    return models


def test_every_wire_field_has_a_description():
    models = wire_models()
    assert len(models) >= 4
    undocumented = [
        f"{m.__module__}.{m.__name__}.{name}"
        for m in models
        for name, field in m.model_fields.items()
        if not (field.description and field.description.strip())
    ]
    assert undocumented == []


def test_frame_chunk_round_trip():
    rng = np.random.default_rng(3)
    chunk = FrameChunk(
        start_frame=120,
        fps=30.0,
        root_positions=rng.normal(size=(5, 3)).astype(np.float32),
        rotations=rng.normal(size=(5, 21, 4)).astype(np.float32),
        segment_ids=np.array([0, 0, 1, 1, 2], dtype=np.int32),
    )
    data = encode_frame_chunk(chunk)
    # compact: 4 bytes per float plus a short header
    assert len(data) < 5 * (3 + 84) * 4 + 200
    back = decode_frame_chunk(data)
    assert back.start_frame == 120 and back.fps == 30.0 and back.nframes == 5
    assert np.array_equal(back.root_positions, chunk.root_positions)
    assert np.array_equal(back.rotations, chunk.rotations)
    assert back.segment_ids.tolist() == [0, 0, 1, 1, 2]


@pytest.mark.parametrize(
    "data,message",
    [(b"nope", "magic"), (b"SMF1\x05\x00\x00\x00{bad}", "not JSON")],
)
def test_bad_chunks_are_rejected(data, message):
    with pytest.raises(ValueError, match=message):
        decode_frame_chunk(data)


def test_truncated_chunk_body_is_rejected():
    chunk = FrameChunk(0, 30.0, np.zeros((2, 3), np.float32), np.zeros((2, 3, 4), np.float32), np.zeros(2, np.int32))
    with pytest.raises(ValueError, match="expected"):
        decode_frame_chunk(encode_frame_chunk(chunk)[:-4])
    with pytest.raises(ValueError, match="rotations must be"):
        encode_frame_chunk(FrameChunk(0, 30.0, np.zeros((2, 3)), np.zeros((3, 3, 4)), np.zeros(2)))


@pytest.mark.parametrize("field,value", [("seed", "3"), ("seed", 2.5), ("fps", "30")])
def test_generate_request_does_not_coerce_numbers(field, value):
    from pydantic import ValidationError

    from proto.v1.gateway import GenerateRequest

    with pytest.raises(ValidationError) as info:
        GenerateRequest.model_validate({"story": "He waves.", "scene_name": "park", field: value})
    assert info.value.errors()[0]["loc"] == (field,)
    assert GenerateRequest.model_validate({"story": "x", "scene_name": "park", "fps": 24}).fps == 24.0


def test_blend_stream_messages_round_trip_and_the_old_first_message_parses():
    from proto.v1.blend import (
        BlendSegment,
        BlendStreamDone,
        BlendStreamEnd,
        BlendStreamError,
        BlendStreamSegment,
        BlendStreamStart,
        parse_blend_stream_message,
        parse_blend_stream_reply,
        parse_blend_stream_start,
    )
    from proto.v1.common import ClipRef, ErrorBody

    start = BlendStreamStart(method="inertialization", transition_frames=7)
    assert parse_blend_stream_start(start.model_dump_json()) == start
    # Clients written before the protocol was declared send the options without a type.
    assert parse_blend_stream_start('{"method": "inertialization", "transition_frames": 7}') == start
    segment = BlendStreamSegment(segment=BlendSegment(clip=ClipRef(db_version="v", clip_id=3, start=0, stop=9),
                                                      segment_index=2))
    for message in (segment, BlendStreamEnd()):
        assert parse_blend_stream_message(message.model_dump_json(), 0) == message
    error = BlendStreamError(error=ErrorBody(type="not_found", message="no clip 9", field="segments[0].clip"))
    for reply in (BlendStreamDone(), error):
        assert parse_blend_stream_reply(reply.model_dump_json()) == reply


@pytest.mark.parametrize(
    "text, field",
    [
        ('{"type": "segment", "segment": {"segment_index": 0}}', "segments[5].clip"),
        ('{"type": "segment", "segment": {"clip": {"db_version": "v", "clip_id": 1, "start": 0, "stop": 2, '
         '"translation_m": [0, "x"]}, "segment_index": 0}}', "segments[5].clip.translation_m[1]"),
        ('{"type": "stop"}', "type"),
        ('{"type": "end", "reason": "done"}', "reason"),
        ("not json", None),
    ],
)
def test_a_malformed_blend_stream_message_names_its_field(text, field):
    from proto.v1.blend import BlendStreamMessageError, parse_blend_stream_message

    with pytest.raises(BlendStreamMessageError) as info:
        parse_blend_stream_message(text, 5)
    assert info.value.field == field
    assert str(info.value).startswith(f"{field or 'message'}: ")
