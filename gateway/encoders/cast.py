"""Output formats of a story with several characters (gateway.pipeline.cast.CastGeneration).

JSON: one proto.v1.gateway.CastResult, `characters: [{name, plan, frames, picks, metrics}]`.
NDJSON / SSE / WebSocket: a CastMessage first, then every character's PlanMessage, then for
each stretch of frames (GatewaySettings.frames_per_message) every character in turn: its
picks that begin in the stretch, then its frames; then every character's DoneMessage. Each of
these carries `character`. A LiveCast (gateway.pipeline.cast_stream) sends the frames as they
are final, while the cast is still generated and checked: its first CastMessage is not `final`
(no spacing yet), its plans are as planned, and a final CastMessage comes before the dones.
GLB: one file, a skeleton and a body per character, one animation (motioncore.glb_cast). BVH
holds one skeleton: `storymotion generate -o out.bvh` writes out.<name>.bvh per character
(cast_bvh_files); POST /v1/generate answers 422 for it.
"""

from __future__ import annotations

import json
import logging
import re
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from gateway.encoders.bvh import bvh_header, bvh_lines
from gateway.encoders.messages import dumps, frames_json
from gateway.pipeline.cast import CAST_FORMATS, CastGeneration, CastOutcome, CharacterRun, check_cast_format
from gateway.pipeline.cast_stream import LiveCast
from motioncore import CANONICAL_FPS
from motioncore.skeleton import Skeleton
from proto.v1.frames import FrameChunk
from proto.v1.gateway import (
    CastMessage,
    CastResult,
    CastSpacing,
    CharacterResult,
    ErrorMessage,
    PickMessage,
    PlanMessage,
)
from proto.v1.retrieval import Pick

log = logging.getLogger("storymotion.gateway.cast")


def _outcome(generation: CastGeneration | LiveCast) -> CastOutcome:
    if generation.outcome is None:
        raise RuntimeError("the cast is still being generated")
    return generation.outcome


def spacing_message(generation: CastGeneration | LiveCast) -> CastSpacing:
    s = _outcome(generation).spacing
    return CastSpacing(min_hip_distance_m=s.min_hip_distance_m, close_frames=s.close_frames,
                       closest_pair=None if s.closest_pair is None else list(s.closest_pair))


def cast_message(generation: CastGeneration | LiveCast) -> CastMessage:
    o = _outcome(generation)
    return CastMessage(characters=[r.name for r in o.runs], cast=o.cast, spacing=spacing_message(generation),
                       seeds=[r.seed for r in o.runs], regenerations=o.regenerations, warnings=o.warnings)


def _chunk(run: CharacterRun) -> FrameChunk:
    """All of a character's frames as one chunk (output fps)."""
    return _joined(run.chunks, run.fps)


def _joined(chunks: list[FrameChunk], fps: float) -> FrameChunk:
    return FrameChunk(
        start_frame=0, fps=fps,
        root_positions=np.concatenate([x.root_positions for x in chunks]),
        rotations=np.concatenate([x.rotations for x in chunks]),
        segment_ids=np.concatenate([x.segment_ids for x in chunks]),
    )


def _stretch(chunk: FrameChunk, start: int, stop: int) -> FrameChunk:
    return FrameChunk(start_frame=start, fps=chunk.fps, root_positions=chunk.root_positions[start:stop],
                      rotations=chunk.rotations[start:stop], segment_ids=chunk.segment_ids[start:stop])


def _named(text: str, name: str) -> str:
    """A message's JSON text with `"character": name` added last."""
    assert text.endswith("}")
    return text[:-1] + ',"character":' + json.dumps(name) + "}"


class _Sender:
    """Every character's picks and frames, sent up to a frame in stretches of `per` frames, each
    character in turn (a pick goes out before the stretch its first frame is in)."""

    def __init__(self, generation, names: list[str], fps: float, per: int) -> None:  # noqa: ANN001
        self.generation = generation
        self.names = names
        self.fps = fps
        self.per = per
        self.frames = [0] * len(names)  # frames sent, per character
        self.picks = [0] * len(names)
        self.sent: list[list[np.ndarray]] = [[] for _ in names]  # the root positions sent (checked at the end)

    def upto(self, stop: int, picks: list[list[Pick]], whole: list[FrameChunk | None],
             ends: list[int]) -> Iterator[tuple[str, str]]:
        """Send every frame before `stop` (at most `ends[k]` for character k) and the picks that start there."""
        scale = self.fps / CANONICAL_FPS
        begin = min(self.frames)
        for start in range(begin - begin % self.per, stop, self.per):
            end = min(start + self.per, stop)
            for k, name in enumerate(self.names):
                while self.picks[k] < len(picks[k]) and picks[k][self.picks[k]].output_start_frame * scale < end:
                    yield "pick", PickMessage(pick=picks[k][self.picks[k]], character=name).model_dump_json()
                    self.picks[k] += 1
                chunk = whole[k]
                lo, hi = max(start, self.frames[k]), min(end, ends[k])
                if chunk is None or lo >= hi:
                    continue
                part = _stretch(chunk, lo, hi)
                self.frames[k] = hi
                self.sent[k].append(part.root_positions)
                self.generation.frames_sent += part.nframes
                if self.generation.first_frame_s is None and hasattr(self.generation, "started"):
                    self.generation.first_frame_s = time.perf_counter() - self.generation.started
                yield "frames", _named(dumps({"type": "frames", "frames": frames_json(part)}), name)


def cast_message_texts(generation) -> Iterator[tuple[str, str]]:  # noqa: ANN001 - CastGeneration | LiveCast
    """(type, JSON text) of every message of the stream, in order (see the module docstring)."""
    if not getattr(generation, "live", False):
        yield from _whole_texts(generation)
        return
    try:
        yield from _live_texts(generation)
    except Exception as exc:  # noqa: BLE001 - reported in band; the status line is already sent
        from gateway.errors import error_body

        _, body, _ = error_body(exc)
        log.warning("a cast's generation failed after its stream started: %s", body.message)
        yield "error", ErrorMessage(error=body).model_dump_json()


def _whole_texts(generation: CastGeneration) -> Iterator[tuple[str, str]]:
    yield "cast", cast_message(generation).model_dump_json()
    runs = generation.runs
    for run in runs:
        message = PlanMessage(plan=run.plan, skeleton=run.skeleton, nframes=max(run.nframes, 1), fps=run.fps,
                              timing="generated", character=run.name)
        yield "plan", message.model_dump_json()
    per = max(1, int(generation.pipeline.settings.frames_per_message))
    sender = _Sender(generation, [r.name for r in runs], generation.fps, per)
    yield from sender.upto(generation.nframes, [r.picks for r in runs],
                           [_chunk(r) if r.chunks else None for r in runs], [r.nframes for r in runs])
    for k, run in enumerate(runs):
        for pick in run.picks[sender.picks[k]:]:
            yield "pick", PickMessage(pick=pick, character=run.name).model_dump_json()
        yield "done", run.done.model_copy(update={"character": run.name}).model_dump_json()


def _live_texts(generation: LiveCast) -> Iterator[tuple[str, str]]:
    """A LiveCast's stream: a first CastMessage (final false) and the plans as planned; each
    character's frames and picks as the final horizon passes them; then the rest, a final
    CastMessage and the done messages."""
    names = generation.names
    yield "cast", CastMessage(final=False, characters=names, cast=generation.cast,
                              seeds=generation.seeds).model_dump_json()
    for message in generation.plan_messages():
        yield "plan", message.model_dump_json()
    per = max(1, int(generation.pipeline.settings.frames_per_message))
    sender = _Sender(generation, names, generation.fps, per)
    for horizon, parts in generation.horizons():
        whole = [_joined(p.chunks, generation.fps) if p.chunks else None for p in parts]
        yield from sender.upto(horizon, [p.picks for p in parts], whole, [p.nframes for p in parts])
    runs = generation.runs
    changed = [r.name for k, r in enumerate(runs) if not _sent_is(sender.sent[k], r)]
    last = cast_message(generation)
    if changed:  # a regeneration before the horizon: a fault of the horizon's reasoning, said, not hidden
        log.error("cast stream: frames of %s changed after they were sent", changed)
        last = last.model_copy(update={"warnings": [*last.warnings, (
            f"frames of {', '.join(changed)} sent early were generated again; the done messages' frames are "
            "not those sent")]})
    yield from sender.upto(generation.nframes, [r.picks for r in runs],
                           [_chunk(r) if r.chunks else None for r in runs], [r.nframes for r in runs])
    yield "cast", last.model_dump_json()
    for k, run in enumerate(runs):
        for pick in run.picks[sender.picks[k]:]:
            yield "pick", PickMessage(pick=pick, character=run.name).model_dump_json()
        yield "done", run.done.model_copy(update={"character": run.name}).model_dump_json()


def _sent_is(sent: list[np.ndarray], run: CharacterRun) -> bool:
    """True when the frames sent early are the run's first frames, bit for bit."""
    if not sent:
        return True
    early = np.concatenate(sent)
    mine = _chunk(run).root_positions if run.chunks else np.zeros((0, 3), np.float32)
    return len(mine) >= len(early) and np.array_equal(mine[: len(early)], early)


def encode_cast_ndjson(generation: CastGeneration) -> Iterator[bytes]:
    for _, text in cast_message_texts(generation):
        yield (text + "\n").encode()


def encode_cast_sse(generation: CastGeneration) -> Iterator[bytes]:
    for kind, text in cast_message_texts(generation):
        yield f"event: {kind}\ndata: {text}\n\n".encode()


def character_result(run: CharacterRun) -> dict:
    """A proto.v1.gateway.CharacterResult as a dict (frames straight from numpy)."""
    done = run.done
    head = CharacterResult(
        name=run.name, style=run.member.style, seed=run.seed, plan=run.plan, nframes=run.nframes, frames=[],
        picks=run.picks, metrics=done.metrics, timeline=done.timeline, sources=done.sources,
        synthesized_share=done.synthesized_share,
    ).model_dump(mode="json")
    head["frames"] = frames_json(_chunk(run)) if run.chunks else []
    return head


def cast_result(generation: CastGeneration) -> dict:
    """The proto.v1.gateway.CastResult of the generation, as a JSON-ready dict."""
    o = generation.outcome
    first = o.runs[0]
    result = CastResult(
        skeleton=first.skeleton, fps=generation.fps, nframes=generation.nframes, characters=[], cast=o.cast,
        spacing=spacing_message(generation), seeds=[r.seed for r in o.runs], regenerations=o.regenerations,
        attribution=first.done.attribution, warnings=o.warnings,
    ).model_dump(mode="json")
    result["characters"] = [character_result(r) for r in o.runs]
    return result


def encode_cast_json(generation: CastGeneration) -> Iterator[bytes]:
    yield dumps(cast_result(generation)).encode()


def encode_cast_glb(generation: CastGeneration) -> Iterator[bytes]:
    from gateway.encoders.glb import rig_body
    from motioncore.glb_cast import cast_to_glb
    from motioncore.rig import Rig

    rig = generation.pipeline.db.rig
    runs = generation.runs
    rt = generation.pipeline.retargeter(generation.request)
    if rt is not None:
        rig = rt.target
    if rig is None:
        rig = Rig.identity_rest(generation.pipeline.db.skeleton)
    tracks = [(r.name, _chunk(r).rotations, _chunk(r).root_positions) for r in runs if r.chunks]
    extras = {"storymotion": {
        "characters": [{"name": r.name, "plan": r.plan.model_dump(mode="json"),
                        "picks": [p.model_dump(mode="json") for p in r.picks],
                        "metrics": r.done.metrics.model_dump(mode="json"), "nframes": r.nframes} for r in runs],
        "spacing": spacing_message(generation).model_dump(mode="json"),
        "warnings": generation.outcome.warnings, "fps": generation.fps,
        "attribution": runs[0].done.attribution,
    }}
    yield cast_to_glb(rig, tracks, generation.fps, mesh=rig_body(rig), copyright=runs[0].done.attribution,
                      extras=extras)


CAST_ENCODERS = {"json": encode_cast_json, "ndjson": encode_cast_ndjson, "sse": encode_cast_sse,
                 "glb": encode_cast_glb}


def encoder_for(generation, fmt):  # noqa: ANN001, ANN201 - Generation | CastGeneration, FormatSpec -> encoder
    """The format's encoder, or its form for a story with several characters."""
    if getattr(generation, "cast_story", False):
        return CAST_ENCODERS[fmt.name]  # start_cast checked the format is one of them
    return fmt.encoder


def character_file_name(name: str) -> str:
    """A character's name as a file name part: 'the old man' -> 'the-old-man'."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", name).strip("-.") or "character"


def cast_bvh_files(generation: CastGeneration, out: Path) -> list[Path]:
    """One BVH per character: out.bvh -> out.<name>.bvh; the paths written."""
    rt = generation.pipeline.retargeter(generation.request)
    skeleton: Skeleton = generation.pipeline.db.skeleton if rt is None else rt.target.skeleton
    paths: list[Path] = []
    for run in generation.runs:
        path = out.with_name(f"{out.stem}.{character_file_name(run.name)}{out.suffix}")
        if path in paths:  # two names that read alike as files
            path = out.with_name(f"{out.stem}.{character_file_name(run.name)}-{run.index + 1}{out.suffix}")
        with path.open("w") as fh:
            fh.write(bvh_header(skeleton, run.nframes, run.fps))
            for chunk in run.chunks:
                fh.write("\n".join(bvh_lines(skeleton, chunk)) + "\n")
        paths.append(path)
    return paths


__all__ = ["CAST_ENCODERS", "CAST_FORMATS", "cast_bvh_files", "cast_message_texts", "cast_result",
           "character_file_name", "check_cast_format", "encoder_for"]
