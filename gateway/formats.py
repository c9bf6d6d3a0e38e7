"""The registry of output formats: one entry per format, read by everything that serves one.

POST /v1/generate (media type, file name, its OpenAPI content), the pipeline (whether every
pick is made before the first byte), batch jobs (which formats a job may store, and how its
result is served), the CLI (`-o` suffixes) and `gateway.encoders.ENCODERS` all look a format up
here. Registering a format also makes proto accept its name (proto.v1.gateway.add_output_format),
so adding one is its encoder plus its entry, and a line in proto's MEDIA_TYPES (and
JOB_RESULT_FORMATS) when clients that validate with proto alone should know it too.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from gateway.encoders.binary import encode_binary
from gateway.encoders.bvh import encode_bvh
from gateway.encoders.glb import encode_glb
from gateway.encoders.messages import encode_json_result, encode_ndjson, encode_sse
from proto.v1.gateway import MEDIA_TYPES, add_output_format, remove_output_format

if TYPE_CHECKING:
    from gateway.pipeline.orchestrator import Generation

Encoder = Callable[["Generation"], Iterator[bytes]]


@dataclass(frozen=True)
class FormatSpec:
    """One output format of a generation."""

    name: str  # the request's `format`
    media_type: str
    encoder: Encoder  # Generation -> the response body, in chunks
    suffixes: tuple[str, ...] = ()  # `storymotion generate -o` suffixes; the first names a served file
    prematched: bool = False  # every pick is made before the first byte (the file states its length up front)
    file: bool = False  # a file: served with Content-Disposition (storymotion.<suffix>, <job id>.<suffix>)
    job_result: bool = False  # a batch job may store it; GET /v1/jobs/{id}/result serves the bytes
    # a stream of messages for motion of any length (NDJSON, SSE, binary records; the WebSocket
    # too): bounded by its key's frames per second (gateway.security.streamrate), not by a
    # per-request total; the others are bodies, held to GatewaySettings.max_output_joint_frames
    stream: bool = False
    openapi: dict = field(default_factory=dict)  # its media type's content in the OpenAPI

    @property
    def suffix(self) -> str:
        return self.suffixes[0] if self.suffixes else f".{self.name}"


_REGISTRY: dict[str, FormatSpec] = {}


def register_format(fmt: FormatSpec, *, replace: bool = False) -> FormatSpec:
    if fmt.name in _REGISTRY and not replace:
        raise ValueError(f"output format {fmt.name!r} is already registered")
    clash = {s: f.name for f in _REGISTRY.values() if f.name != fmt.name for s in f.suffixes}
    taken = [s for s in fmt.suffixes if s in clash]
    if taken:
        raise ValueError(f"output format {fmt.name!r}: suffix {taken[0]} is {clash[taken[0]]!r}'s")
    _REGISTRY[fmt.name] = fmt
    add_output_format(fmt.name, fmt.media_type, job_result=fmt.job_result)
    return fmt


def unregister_format(name: str) -> None:
    """Remove a format (tests that register a toy one take it out again)."""
    if _REGISTRY.pop(name, None) is not None:
        remove_output_format(name)


def get_format(name: str) -> FormatSpec:
    """The format `name` (KeyError when none is registered; requests are validated before)."""
    return _REGISTRY[name]


def formats() -> list[FormatSpec]:
    return list(_REGISTRY.values())


def format_for_suffix(suffix: str) -> FormatSpec | None:
    """The format a file suffix (".bvh", case-insensitive) asks for, if any."""
    suffix = suffix.lower()
    return next((f for f in _REGISTRY.values() if suffix in f.suffixes), None)


def openapi_content(*, job_results: bool = False) -> dict:
    """OpenAPI `content` of a response in any format (only the jobs' stored ones with job_results).

    application/json comes first: generated clients (openapi-python-client) type a response by
    its first media type they can parse, so the JSON result is what they return; the streams
    and files are raw bodies (strings, bytes) that they leave to the caller.
    """
    out: dict = {}
    for f in sorted(_REGISTRY.values(), key=lambda f: f.media_type != "application/json"):
        if f.openapi and (f.job_result or not job_results):
            out.setdefault(f.media_type, f.openapi)
    return out


def sse_content(event: dict) -> dict:
    """An SSE media type: a raw body for generators, `itemSchema` (OpenAPI 3.2) for each event.

    No `schema`: with `itemSchema` beside it, a `schema` describes the whole stream (what
    schemathesis validates it against), and generators would type the body as that."""
    return {"itemSchema": event}


def _text(description: str, item: str | None = None) -> dict:
    out: dict = {"schema": {"type": "string", "description": description}}
    if item is not None:  # each line of a sequential media type (OpenAPI 3.2 itemSchema)
        out["itemSchema"] = {"$ref": f"#/components/schemas/{item}"}
    return out


def _binary(description: str) -> dict:
    return {"schema": {"type": "string", "format": "binary", "description": description}}


for _fmt in (
    FormatSpec("ndjson", MEDIA_TYPES["ndjson"], encode_ndjson, (".ndjson", ".jsonl"), stream=True, openapi=_text(
        "One stream message (PlanMessage, PickMessage, FramesMessage, DoneMessage, ErrorMessage; a story with "
        "several characters: a CastMessage first, and `character` on the others) per line.",
        item="StreamMessage")),
    FormatSpec("sse", MEDIA_TYPES["sse"], encode_sse, (".sse",), stream=True, openapi=sse_content({
        "type": "object",
        "description": "One SSE event per stream message: `event: <type>`, `data: <message JSON>`.",
        "properties": {
            "event": {"type": "string", "enum": ["plan", "pick", "frames", "done", "error", "cast"]},
            "data": {"type": "string", "description": "The message as in the NDJSON form.",
                     "contentMediaType": "application/json",
                     "contentSchema": {"$ref": "#/components/schemas/StreamMessage"}},
        },
        "required": ["event", "data"],
    })),
    FormatSpec("bvh", MEDIA_TYPES["bvh"], encode_bvh, (".bvh",), prematched=True, file=True, job_result=True,
                 openapi=_text("BVH: header first, then one motion line per frame.")),
    FormatSpec("binary", MEDIA_TYPES["binary"], encode_binary, (".bin",), stream=True,
                 openapi=_binary("Length-prefixed records: SMF1 frame chunks and JSON messages.")),
    FormatSpec("json", MEDIA_TYPES["json"], encode_json_result, (".json",), job_result=True,
                 openapi={"schema": {"$ref": "#/components/schemas/GenerateResult"},
                          "x-several-characters": {"$ref": "#/components/schemas/CastResult"}}),
    FormatSpec("glb", MEDIA_TYPES["glb"], encode_glb, (".glb",), prematched=True, file=True, job_result=True,
                 openapi=_binary("GLB (glTF 2.0 binary): a skinned character (one per character of the story) "
                                 "and one animation, sent once complete.")),
):
    register_format(_fmt)
