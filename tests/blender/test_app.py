"""The HTTP service: success path in the binary wire form, and every bad input is a clear 4xx."""

from __future__ import annotations

import json

import numpy as np
import pytest
from fastapi.testclient import TestClient

from proto.v1.blend import FRAMES_MEDIA_TYPE, split_frame_chunks
from proto.v1.frames import FrameChunk, encode_frame_chunk
from services.blender.app import create_app
from services.blender.domain import Blender
from tests.blender.conftest import synthetic_clip, tiny_model


@pytest.fixture()
def client(synth_db, settings):
    blender = Blender(synth_db, tiny_model(), settings)
    with TestClient(create_app(settings, blender)) as c:
        yield c


def _request(db, **overrides):
    body = {
        "segments": [
            {"clip": {"db_version": db.version, "clip_id": 0, "start": 0, "stop": 40}, "segment_index": 0},
            {
                "clip": {
                    "db_version": db.version,
                    "clip_id": 1,
                    "start": 5,
                    "stop": 45,
                    "rotation_deg": 30,
                    "translation_m": [1, 2],
                },
                "segment_index": 1,
            },
        ],
        "method": "pmt",
        "transition_frames": 12,
    }
    body.update(overrides)
    return body


def _raw(nframes=30, njoints=21, seed=0, segment=0):
    rot, root = synthetic_clip(nframes, seed)
    rot = rot[:, :njoints]
    return encode_frame_chunk(
        FrameChunk(0, 30.0, root.astype(np.float32), rot.astype(np.float32), np.full(nframes, segment, np.int32))
    )


def _assert_error(resp, status, field=None):
    assert resp.status_code == status, resp.text
    err = resp.json()["error"]
    assert err["type"] and err["message"]
    if field is not None:
        assert err["field"] == field, err


def test_health_ready_info(client):
    assert client.get("/healthz").json() == {"status": "ok"}
    assert client.get("/readyz").status_code == 200
    info = client.get("/v1/blend/info").json()
    assert "pmt" in info["methods"] and info["max_transition_frames"] == 70 and info["njoints"] == 21


def test_blend_refs_returns_binary_frames(client, synth_db):
    resp = client.post("/v1/blend", json=_request(synth_db))
    assert resp.status_code == 200 and resp.headers["content-type"].startswith(FRAMES_MEDIA_TYPE)
    chunks = split_frame_chunks(resp.content)
    assert [c.nframes for c in chunks] == [40, 40] and chunks[1].start_frame == 40
    assert set(chunks[1].segment_ids) == {1}


def test_blend_raw_frames(client):
    body = _raw(30, seed=1, segment=4) + _raw(25, seed=2, segment=5)
    resp = client.post("/v1/blend/frames?method=inertialization&transition_frames=8", content=body)
    assert resp.status_code == 200
    assert [c.nframes for c in split_frame_chunks(resp.content)] == [30, 25]


@pytest.mark.parametrize("frames", [0, -3, 71, 1000])
def test_transition_length_out_of_range(client, synth_db, frames):
    _assert_error(client.post("/v1/blend", json=_request(synth_db, transition_frames=frames)), 422, "transition_frames")


def test_unknown_clip_reference(client, synth_db):
    body = _request(synth_db)
    body["segments"][1]["clip"]["clip_id"] = 4242
    _assert_error(client.post("/v1/blend", json=body), 404, "segments[1].clip.clip_id")


def test_clip_frame_range_and_db_version(client, synth_db):
    body = _request(synth_db)
    body["segments"][0]["clip"]["stop"] = 10_000
    _assert_error(client.post("/v1/blend", json=body), 422, "segments[0].clip.stop")
    body = _request(synth_db)
    body["segments"][0]["clip"]["db_version"] = "some-other-db"
    _assert_error(client.post("/v1/blend", json=body), 409, "segments[0].clip.db_version")


def test_unknown_method_and_malformed_body(client, synth_db):
    _assert_error(client.post("/v1/blend", json=_request(synth_db, method="magic")), 422, "method")
    _assert_error(client.post("/v1/blend", json={"segments": []}), 422, "segments")
    _assert_error(client.post("/v1/blend/frames?method=magic", content=_raw()), 422, "method")
    _assert_error(client.post("/v1/blend/frames", content=b"not frames"), 422, "body")
    _assert_error(client.post("/v1/blend/frames", content=b""), 422, "body")


def test_wrong_joint_count(client):
    _assert_error(client.post("/v1/blend/frames", content=_raw(njoints=20)), 422, "clips[0].rotations")


def test_nan_frames(client):
    rot, root = synthetic_clip(20, 0)
    root[5, 0] = np.nan
    body = encode_frame_chunk(
        FrameChunk(0, 30.0, root.astype(np.float32), rot.astype(np.float32), np.zeros(20, np.int32))
    )
    _assert_error(client.post("/v1/blend/frames", content=body), 422, "clips[0]")


def test_model_method_without_checkpoint(synth_db, settings):
    with TestClient(create_app(settings, Blender(synth_db, None, settings))) as c:
        _assert_error(c.post("/v1/blend", json=_request(synth_db)), 422, "method")
        assert c.post("/v1/blend", json=_request(synth_db, method="interpolation")).status_code == 200


def _ws_blend(client, db, segments, start=None):
    frames, final = [], None
    with client.websocket_connect("/v1/blend/stream") as ws:
        ws.send_json(start or {"method": "pmt", "transition_frames": 12})
        for seg in segments:
            ws.send_json({"type": "segment", "segment": seg})
        ws.send_json({"type": "end"})
        while True:
            msg = ws.receive()
            if msg.get("bytes") is not None:
                frames.append(split_frame_chunks(msg["bytes"])[0])
                continue
            final = json.loads(msg["text"])
            break
    return frames, final


def test_websocket_stream_blends_segments_in_order(client, synth_db):
    segs = _request(synth_db)["segments"]
    frames, final = _ws_blend(client, synth_db, segs)
    assert final == {"type": "done"}
    assert sum(c.nframes for c in frames) == 80
    assert [c.start_frame for c in frames] == sorted(c.start_frame for c in frames)


def test_websocket_stream_reports_bad_input(client, synth_db):
    _, final = _ws_blend(client, synth_db, [], start={"method": "pmt", "transition_frames": 0})
    assert final["type"] == "error" and final["error"]["field"] == "transition_frames"
    segs = _request(synth_db)["segments"]
    segs[1]["clip"]["clip_id"] = 777
    _, final = _ws_blend(client, synth_db, segs)
    assert final["error"]["type"] == "not_found" and final["error"]["field"] == "segments[1].clip.clip_id"
    segs[1] = {"clip": {"clip_id": "x"}}
    _, final = _ws_blend(client, synth_db, segs)
    assert final["error"]["type"] == "validation_error", final
    assert final["error"]["field"].startswith("segments[1]"), final


def _ws_exchange(client, messages):
    """Send `messages` as they are (dict: JSON text, bytes: binary); the first text reply."""
    with client.websocket_connect("/v1/blend/stream") as ws:
        for message in messages:
            ws.send_bytes(message) if isinstance(message, bytes) else ws.send_json(message)
        while True:
            reply = ws.receive()
            if reply.get("text") is not None:
                return json.loads(reply["text"])


@pytest.mark.parametrize(
    "first, later, field",
    [
        ({"method": "pmt", "transition_frames": "ten"}, [], "transition_frames"),
        ({"method": "blend_harder"}, [], "method"),
        ({"method": "pmt", "speed": 2}, [], "speed"),
        ({"type": "segment"}, [], "type"),
        (None, [{"type": "segmnet"}], "type"),
        (None, [{"segment": "SEG0"}], "type"),
        (None, [{"type": "segment"}], "segment"),
        (None, [{"type": "segment", "segment": "SEG0", "extra": 1}], "extra"),
        (None, [{"type": "segment", "segment": "SEG0"}, {"type": "segment", "segment": {"segment_index": 1}}],
         "segments[1].clip"),
        (None, [{"type": "segment", "segment": "SEG0"}, {"type": "segment", "segment": "BAD_INDEX"}],
         "segments[1].segment_index"),
        (None, [{"type": "end", "now": True}], "now"),
    ],
)
def test_websocket_stream_names_the_field_of_a_malformed_message(client, synth_db, first, later, field):
    seg = _request(synth_db)["segments"][0]
    named = {"SEG0": seg, "BAD_INDEX": {**seg, "segment_index": -1}}

    def fill(message):  # placeholders for a valid / a bad segment
        return {k: named.get(v, v) if isinstance(v, str) else v for k, v in message.items()}

    start = first or {"method": "interpolation", "transition_frames": 12}
    reply = _ws_exchange(client, [start, *(fill(m) for m in later), {"type": "end"}])
    assert reply["type"] == "error", reply
    assert reply["error"]["type"] == "validation_error" and reply["error"]["field"] == field, reply
    assert field in reply["error"]["message"]


def test_websocket_stream_refuses_a_binary_client_message(client, synth_db):
    seg = _request(synth_db)["segments"][0]
    reply = _ws_exchange(client, [{"method": "interpolation"}, {"type": "segment", "segment": seg}, b"SMF1"])
    assert reply["type"] == "error" and reply["error"]["type"] == "validation_error"
    assert "binary" in reply["error"]["message"]


def test_positions_and_rotations_outside_a_physical_range(client, synth_db):
    rot, root = synthetic_clip(30, 1)
    far = encode_frame_chunk(
        FrameChunk(
            0, 30.0, (root + np.array([1e30, 0, 0])).astype(np.float32), rot.astype(np.float32), np.ones(30, np.int32)
        )
    )
    _assert_error(client.post("/v1/blend/frames", content=_raw() + far), 422, "clips[1].root_positions")
    stretched = encode_frame_chunk(
        FrameChunk(0, 30.0, root.astype(np.float32), (rot * 1.5).astype(np.float32), np.zeros(30, np.int32))
    )
    _assert_error(client.post("/v1/blend/frames", content=stretched), 422, "clips[0].rotations")
    body = _request(synth_db)
    body["segments"][1]["clip"]["translation_m"] = [1e30, 0]
    _assert_error(client.post("/v1/blend", json=body), 422, "segments[1].clip.translation_m")
