"""Rigs a generation is retargeted to: the server's (every *.bvh and *.glb in settings.rigs_dir)
or inline (proto.v1.rig.RigSpec); and the database's own rig, its canonical T-pose.

Resolving a request's rig happens before any output (Pipeline.start, and gateway.validation
for jobs), so an unknown name is a 404 and a rig that cannot be read a 422, both naming the
field. Retargeters are cached per rig (by name, or by the inline content's hash).
"""

from __future__ import annotations

import base64
import binascii
import hashlib
import logging
import threading
from collections import OrderedDict
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import numpy as np

from gateway.errors import DeadlineExceeded, GatewayError, NotFound
from motioncore import CANONICAL_FPS
from motioncore.body import find_body
from motioncore.budget import BudgetExceeded
from motioncore.bvh import BvhError, read_bvh
from motioncore.canonical_pose import standing_frame, tpose_rig
from motioncore.retarget import Retargeter, build_retargeter, retarget
from motioncore.rig import RetargetError, Rig
from motioncore.rig_bvh import rig_from_bvh
from motioncore.skeleton import Skeleton
from proto.v1.common import SkeletonMessage
from proto.v1.frames import FrameChunk
from proto.v1.rig import RigInfo, RigSpec

log = logging.getLogger("storymotion.gateway")

REFERENCE_SAMPLE = 97  # the database's standing reference is looked for among every 97th frame
CACHED_INLINE = 8  # inline rigs' retargeters kept
RETARGET_BATCH_FRAMES = 300  # frames retargeted at once after the first (10 s of motion at 30 fps)


def database_rig(skeleton: Skeleton, positions, rotations, root_positions, foot_rest_m) -> Rig:  # noqa: ANN001
    """The database skeleton's rig: the canonical T-pose of its most upright frame (among every
    REFERENCE_SAMPLE-th of positions (N, J, 3), rotations (N, J, 4), root_positions (N, 3)),
    its lowest foot joint at the lowest planted foot height. An identity rest when the
    skeleton has no humanoid roles (a stand-in database)."""
    try:
        body = find_body(skeleton)
        sample = np.arange(0, len(positions), REFERENCE_SAMPLE)
        frame = int(sample[standing_frame(body, np.asarray(positions[sample], dtype=np.float64))])
        return tpose_rig(skeleton, body, np.asarray(rotations[frame], dtype=np.float64),
                         np.asarray(root_positions[frame], dtype=np.float64), float(np.min(foot_rest_m)))
    except (RetargetError, ValueError) as exc:
        log.warning("the database skeleton has no humanoid T-pose (%s); its GLB rests in the zero pose", exc)
        return Rig.identity_rest(skeleton)


def read_rig(data: bytes, source: str, joint_map: dict[str, str] | None = None) -> tuple[Rig, str, str]:
    """(rig, format, note) of a rig file's bytes: GLB by its magic, else BVH text; RetargetError,
    BvhError or GlbError (all ValueErrors) saying what is wrong."""
    if data[:4] == b"glTF":
        from motioncore.glb import rig_from_glb  # pygltflib: imported for a GLB rig only (CLI start)

        rig = rig_from_glb(data)
        find_body(rig.skeleton, joint_map)  # the roles must be there
        return rig, "glb", "GLB, metres; rest pose: the nodes' transforms"
    rig, note = rig_from_bvh(read_bvh(data.decode("utf-8", errors="replace"), source=source), joint_map=joint_map)
    return rig, "bvh", note


class RigStore:
    """The rigs in a folder, read when first asked for; and the retargeters onto them."""

    def __init__(self, folder: Path | None) -> None:
        self.folder = Path(folder) if folder is not None else None
        self._lock = threading.Lock()
        self._named: dict[str, tuple[Rig, str, str]] = {}
        self._retargeters: OrderedDict[tuple, Retargeter] = OrderedDict()

    def _files(self) -> dict[str, Path]:
        if self.folder is None or not self.folder.is_dir():
            return {}
        return {p.stem: p for p in sorted(self.folder.iterdir()) if p.suffix.lower() in (".bvh", ".glb")}

    def names(self) -> list[str]:
        return sorted(self._files())

    def get(self, name: str) -> tuple[Rig, str, str]:
        with self._lock:
            if name not in self._named:
                path = self._files().get(name)
                if path is None:
                    raise KeyError(name)
                self._named[name] = read_rig(path.read_bytes(), path.name)
            return self._named[name]

    def info(self, source: Rig, name: str) -> RigInfo:
        rig, fmt, note = self.get(name)
        return RigInfo(name=name, format=fmt, joints=rig.skeleton.njoints,
                       leg_scale=round(self._retargeter(("name", name), source, rig, None, None).scale, 4), note=note)

    def _retargeter(self, key: tuple, source: Rig, rig: Rig, joint_map, foot_rest) -> Retargeter:  # noqa: ANN001
        with self._lock:
            if key in self._retargeters:
                self._retargeters.move_to_end(key)
                return self._retargeters[key]
        rt = build_retargeter(source, rig, target_joint_map=joint_map, source_foot_rest_m=foot_rest)
        with self._lock:
            self._retargeters[key] = rt
            while len(self._retargeters) > CACHED_INLINE + len(self._named):
                self._retargeters.popitem(last=False)
        return rt

    def retargeter(self, spec: RigSpec | None, source: Rig, foot_rest_m=None) -> Retargeter | None:  # noqa: ANN001
        """The retargeter for a request's rig (None for none); NotFound / GatewayError (422
        invalid_rig) naming the field."""
        if spec is None:
            return None
        joint_map = dict(spec.joint_map) if spec.joint_map else None
        mapping = tuple(sorted(joint_map.items())) if joint_map else ()
        try:
            if spec.name is not None:
                try:
                    rig, _, _ = self.get(spec.name)
                except KeyError:
                    raise NotFound(f"no rig named {spec.name!r}; known rigs: {', '.join(self.names()) or 'none'}",
                                   field="rig.name") from None
                if joint_map:
                    find_body(rig.skeleton, joint_map)
                return self._retargeter(("name", spec.name, mapping), source, rig, joint_map, foot_rest_m)
            if spec.bvh is not None:
                data, field = spec.bvh.encode(), "rig.bvh"
            else:
                field = "rig.glb_base64"
                try:
                    data = base64.b64decode(spec.glb_base64 or "", validate=True)
                except (binascii.Error, ValueError):
                    raise GatewayError("rig.glb_base64 is not base64", field=field, status=422,
                                       type="invalid_rig") from None
            key = ("inline", hashlib.sha256(data).hexdigest(), mapping)
            with self._lock:
                cached = self._retargeters.get(key)
            if cached is not None:
                return cached
            from motioncore.glb import GlbError

            try:
                rig, _, _ = read_rig(data, "rig", joint_map)
                return self._retargeter(key, source, rig, joint_map, foot_rest_m)
            except (BvhError, GlbError, RetargetError) as exc:
                raise GatewayError(f"cannot use the rig: {exc}", field=field, status=422, type="invalid_rig") from None
            except BudgetExceeded:
                raise DeadlineExceeded(f"reading the rig ({field})") from None
            except Exception as exc:  # noqa: BLE001 - whatever else a file the client wrote trips on
                # the exception's text is a library's, not ours to hand out: logged, not sent
                log.info("inline rig refused: %r", exc)
                raise GatewayError(f"cannot use the rig: the file is not a rig this server can read "
                                   f"({type(exc).__name__})", field=field, status=422, type="invalid_rig") from None
        except RetargetError as exc:
            raise GatewayError(f"cannot retarget to the rig: {exc}", field="rig.joint_map" if joint_map else "rig",
                               status=422, type="invalid_rig") from None


def retarget_chunks(rt: Retargeter, chunks: list[FrameChunk]) -> list[FrameChunk]:
    """Frame chunks of the database skeleton on the retargeter's rig, retargeted together (one
    call: its cost is mostly per call) and split back as they were (float32, as chunks are)."""
    if not chunks:
        return []
    rotations, root = retarget(rt, np.concatenate([c.rotations for c in chunks]),
                               np.concatenate([c.root_positions for c in chunks]))
    rotations, root = rotations.astype(np.float32), root.astype(np.float32)
    out, at = [], 0
    for c in chunks:
        out.append(replace(c, rotations=rotations[at:at + c.nframes], root_positions=root[at:at + c.nframes]))
        at += c.nframes
    return out


def retarget_events(events: Iterator[tuple[str, object]], rt: Retargeter,
                    batch_frames: int = RETARGET_BATCH_FRAMES) -> Iterator[tuple[str, object]]:
    """A generation's events with its frames on the rig. The first frames leave at once; then
    frames are held until batch_frames are there (a retarget costs mostly per call: 30-frame
    calls would cost a quarter of the generation, 300-frame ones a few percent), or the done
    message comes. Picks pass held frames (a segment's pick still comes before its frames)."""
    held: list[FrameChunk] = []
    first = True
    try:
        for kind, payload in events:
            if kind == "frames":
                held.append(payload)  # type: ignore[arg-type]
                if first or sum(c.nframes for c in held) >= batch_frames:
                    for chunk in retarget_chunks(rt, held):
                        yield "frames", chunk
                    held, first = [], False
                continue
            if kind == "done":
                for chunk in retarget_chunks(rt, held):
                    yield "frames", chunk
                held = []
            yield kind, payload
        for chunk in retarget_chunks(rt, held):
            yield "frames", chunk
    finally:
        close = getattr(events, "close", None)
        if close is not None:
            close()


def skeleton_message(skeleton: Skeleton, fps: float = CANONICAL_FPS) -> SkeletonMessage:
    return SkeletonMessage(
        joint_names=list(skeleton.joint_names),
        parents=list(skeleton.parents),
        offsets_m=[[float(v) for v in row] for row in skeleton.offsets],
        end_sites_m={int(k): [float(v) for v in e] for k, e in skeleton.end_sites.items()},
        fps=fps,
    )
