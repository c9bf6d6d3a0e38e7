"""JSON forms of the stream messages (NDJSON lines, SSE events, WebSocket texts, one JSON result).

Frames are built straight from numpy (not through pydantic, which is ~20x slower for
thousands of frames); the shape is proto.v1.gateway.Frame, checked by the tests. Floats are
rounded (positions to 10 µm, quaternion components to 1e-6) so output is compact and a
golden file's diff shows real changes only.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Iterator

import numpy as np

from gateway.errors import error_body
from gateway.pipeline.orchestrator import Generation
from proto.v1.frames import FrameChunk
from proto.v1.gateway import ErrorMessage, PickMessage

log = logging.getLogger("storymotion.gateway")

ROOT_DECIMALS = 5
QUAT_DECIMALS = 6


def frames_json(chunk: FrameChunk) -> list[dict]:
    """proto.v1.gateway.Frame dicts of a chunk."""
    roots = np.round(np.asarray(chunk.root_positions, np.float64), ROOT_DECIMALS).tolist()
    rots = np.round(np.asarray(chunk.rotations, np.float64), QUAT_DECIMALS).tolist()
    segs = np.asarray(chunk.segment_ids).tolist()
    fps = chunk.fps
    return [
        {
            "frame": chunk.start_frame + i,
            "t": round((chunk.start_frame + i) / fps, 6),
            "root": roots[i],
            "rotations": rots[i],
            "segment": segs[i],
        }
        for i in range(chunk.nframes)
    ]


def dumps(obj: dict) -> str:
    return json.dumps(obj, separators=(",", ":"), allow_nan=False)


def message_texts(generation: Generation) -> Iterator[tuple[str, str]]:
    """The stream's messages as (type, JSON text): plan, picks and frames, done (or error).

    Pydantic messages are serialised by pydantic itself (model_dump_json): for a long plan
    (tens of thousands of path samples) that is ~10x faster than dumping a dict.
    """
    yield "plan", generation.plan_message().model_dump_json()
    try:
        for kind, payload in generation.events():
            if kind == "frames":
                yield kind, dumps({"type": "frames", "frames": frames_json(payload)})  # type: ignore[arg-type]
            elif kind == "pick":
                yield kind, PickMessage(pick=payload).model_dump_json()  # type: ignore[arg-type]
            else:
                yield kind, payload.model_dump_json()  # type: ignore[attr-defined]
    except Exception as exc:  # noqa: BLE001 - reported in band; the status line is already sent
        _, body, _ = error_body(exc)
        log.warning("generation failed after the stream started: %s", body.message)
        yield "error", ErrorMessage(error=body).model_dump_json()


def encode_ndjson(generation: Generation) -> Iterator[bytes]:
    for _, text in message_texts(generation):
        yield (text + "\n").encode()


def encode_sse(generation: Generation) -> Iterator[bytes]:
    for kind, text in message_texts(generation):
        yield f"event: {kind}\ndata: {text}\n\n".encode()


_FRAMES_HEAD = '{"type":"frames","frames":['


def encode_json_result(generation: Generation) -> Iterator[bytes]:
    """One proto.v1.gateway.GenerateResult object, sent once complete (an error replaces it).

    The frames are kept as the JSON text of their messages, not as Python lists of floats
    (which took about ten times the size of the result): the object is written around them,
    byte for byte what json.dumps of the whole result gives.
    """
    head: dict = {"plan": None, "skeleton": None, "nframes": generation.nframes, "fps": generation.fps, "picks": []}
    tail: dict = {
        "metrics": None, "sources": [], "attribution": "", "timeline": [], "synthesized_frames": 0,
        "synthesized_share": 0.0, "input_plan": None, "content_hash": None, "from_frame": 0, "changed_segment": None,
    }
    frames: list[str] = []  # each the items of one frames message, without the brackets
    for kind, text in message_texts(generation):
        if kind == "frames":
            assert text.startswith(_FRAMES_HEAD) and text.endswith("]}"), "frames message layout changed"
            if len(text) > len(_FRAMES_HEAD) + 2:
                frames.append(text[len(_FRAMES_HEAD):-2])
            continue
        message = json.loads(text)
        if kind == "plan":
            head["plan"], head["skeleton"] = message["plan"], message["skeleton"]
        elif kind == "pick":
            head["picks"].append(message["pick"])
        elif kind == "done":
            tail.update({key: message[key] for key in tail})
            # the plan and frame count as generated (the plan message had the estimates)
            head.update(plan=message.get("plan") or head["plan"], nframes=message.get("nframes") or head["nframes"])
        else:  # error: nothing else is owed
            yield dumps(message).encode()
            return
    yield (dumps(head)[:-1] + ',"frames":[').encode()
    for i, part in enumerate(frames):
        yield (("," if i else "") + part).encode()
    yield ("]," + dumps(tail)[1:]).encode()
