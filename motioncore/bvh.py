"""BVH reading and writing for any hierarchy.

`read_bvh` keeps a file exactly as written (joints, channel lists, raw channel values) so that
read -> write -> read is lossless; `bvh_to_motion` and `motion_to_bvh` convert to and from the
canonical `Motion` (metres, quaternions).

Position channels on non-root joints: readers disagree (three.js adds them to the OFFSET,
Blender replaces the OFFSET with them). We follow Blender: a joint's position channels, where
present, *replace* its offset. The BVH we write has position channels on the root only, root
OFFSET 0 0 0, and rotation channels on every other joint, which every reader agrees on.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from motioncore import budget
from motioncore.rotations import euler_to_quat, quat_mul, quat_rotate, quat_to_euler
from motioncore.skeleton import Motion, Skeleton

_POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")
_ROTATION_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")
_VALID_CHANNELS = set(_POSITION_CHANNELS + _ROTATION_CHANNELS)

# Caps on a hierarchy, checked while it is read (before any work that grows with it): mocap
# skeletons have 20-100 joints and a depth under 40; a file beyond these is refused
# (40,000 joints cost 13 s of retargeting before any check). The same as motioncore.glb's.
MAX_BVH_JOINTS = 512
MAX_BVH_DEPTH = 128
MAX_NAME_CHARS = 128
_CHECK_EVERY_ROWS = 256  # motion rows parsed between two looks at the time budget
_JOINT_LINE = re.compile(r"^[ \t]*(?:ROOT|JOINT)[ \t]", re.MULTILINE)


class BvhError(ValueError):
    """A BVH file that cannot be read; the message names the line where it applies."""

    def __init__(self, message: str, line: int | None = None, source: str | None = None) -> None:
        where = "".join([f"{source}" if source else "", f" line {line}" if line else ""]).strip()
        super().__init__(f"{where}: {message}" if where else message)
        self.line = line
        self.source = source


@dataclass(frozen=True)
class BvhJoint:
    name: str
    parent: int  # index into BvhFile.joints, -1 for a root
    offset: tuple[float, float, float]  # file units
    channels: tuple[str, ...]  # e.g. ("Xposition", ..., "Zrotation", "Xrotation", "Yrotation")
    end_site: tuple[float, float, float] | None = None  # file units


@dataclass(frozen=True)
class BvhFile:
    joints: tuple[BvhJoint, ...]
    frame_time: float  # seconds per frame
    motion: np.ndarray  # (T, C) float64 raw channel values in file order, C = sum of channel counts

    @property
    def nframes(self) -> int:
        return int(self.motion.shape[0])

    @property
    def channel_slices(self) -> list[slice]:
        slices, start = [], 0
        for j in self.joints:
            slices.append(slice(start, start + len(j.channels)))
            start += len(j.channels)
        return slices


def read_bvh(path_or_text: str | Path, *, source: str | None = None) -> BvhFile:
    """Parse a BVH file (a path, or the text itself when it contains a newline)."""
    if isinstance(path_or_text, Path) or "\n" not in str(path_or_text):
        path = Path(path_or_text)
        source = source or path.name
        try:
            text = path.read_text(encoding="utf-8", errors="replace")
        except OSError as exc:
            raise BvhError(f"cannot read file: {exc}", source=source) from exc
    else:
        text = str(path_or_text)
    return _parse(text, source)


def _parse(text: str, source: str | None) -> BvhFile:
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    if not any(line.strip() for line in lines):
        raise BvhError("file is empty", source=source)
    # the joint cap before any per-token work: a 1 MiB hierarchy of 9,000 joints is 100,000 tokens
    hierarchy = text.split("MOTION", 1)[0]
    declared = sum(1 for _ in _JOINT_LINE.finditer(hierarchy))
    if declared > MAX_BVH_JOINTS:
        raise BvhError(f"the hierarchy has more than {MAX_BVH_JOINTS} joints ({declared})", source=source)
    tokens: list[tuple[str, int]] = []
    motion_line = None
    for lineno, line in enumerate(lines, start=1):
        if line.strip().upper() == "MOTION":
            motion_line = lineno
            break
        tokens.extend((tok, lineno) for tok in line.split())
    if motion_line is None:
        raise BvhError("no MOTION section (truncated file?)", source=source)
    if not tokens or tokens[0][0] != "HIERARCHY":
        raise BvhError("file does not start with HIERARCHY", line=tokens[0][1] if tokens else 1, source=source)

    joints: list[BvhJoint] = []
    pos = 1

    def expect(word: str) -> int:
        nonlocal pos
        if pos >= len(tokens) or tokens[pos][0] != word:
            got = tokens[pos][0] if pos < len(tokens) else "end of hierarchy"
            raise BvhError(f"expected {word!r}, got {got!r}", line=_line_at(tokens, pos), source=source)
        pos += 1
        return tokens[pos - 1][1]

    def number() -> float:
        nonlocal pos
        if pos >= len(tokens):
            raise BvhError("hierarchy ends in the middle of a number list", line=_line_at(tokens, pos), source=source)
        tok, line = tokens[pos]
        try:
            value = float(tok)
        except ValueError:
            raise BvhError(f"expected a number, got {tok!r}", line=line, source=source) from None
        if not math.isfinite(value):
            raise BvhError(f"non-finite value {tok!r}", line=line, source=source)
        pos += 1
        return value

    def parse_joint(parent: int, depth: int) -> None:
        nonlocal pos
        if pos >= len(tokens):
            raise BvhError("hierarchy ends inside a joint", line=_line_at(tokens, pos), source=source)
        name, name_line = tokens[pos]
        if len(joints) >= MAX_BVH_JOINTS:
            raise BvhError(f"the hierarchy has more than {MAX_BVH_JOINTS} joints", line=name_line, source=source)
        if depth > MAX_BVH_DEPTH:
            raise BvhError(f"the hierarchy is deeper than {MAX_BVH_DEPTH} joints", line=name_line, source=source)
        _check_name(name, name_line, source)
        budget.check("reading the BVH hierarchy")
        pos += 1
        expect("{")
        expect("OFFSET")
        offset = (number(), number(), number())
        channels: tuple[str, ...] = ()
        if pos < len(tokens) and tokens[pos][0] == "CHANNELS":
            pos += 1
            count_tok, count_line = tokens[pos]
            try:
                count = int(count_tok)
            except ValueError:
                raise BvhError(
                    f"channel count {count_tok!r} is not an integer", line=count_line, source=source
                ) from None
            pos += 1
            names = [t for t, _ in tokens[pos : pos + count]]
            bad = [n for n in names if n not in _VALID_CHANNELS]
            if len(names) != count or bad:
                raise BvhError(
                    f"joint {name!r} declares {count} channels but lists {names}", line=count_line, source=source
                )
            channels = tuple(names)
            pos += count
        index = len(joints)
        joints.append(BvhJoint(name, parent, offset, channels))
        while pos < len(tokens) and tokens[pos][0] != "}":
            word = tokens[pos][0]
            if word == "JOINT":
                pos += 1
                parse_joint(index, depth + 1)
            elif word == "End":
                pos += 1
                expect("Site")
                expect("{")
                expect("OFFSET")
                end = (number(), number(), number())
                expect("}")
                joints[index] = BvhJoint(name, parent, offset, channels, end)
            else:
                raise BvhError(f"unexpected {word!r} in joint {name!r}", line=tokens[pos][1], source=source)
        expect("}")

    while pos < len(tokens):
        if tokens[pos][0] != "ROOT":
            raise BvhError(f"expected ROOT, got {tokens[pos][0]!r}", line=tokens[pos][1], source=source)
        pos += 1
        parse_joint(-1, 0)
    if not joints:
        raise BvhError("hierarchy has no joints", source=source)

    nchannels = sum(len(j.channels) for j in joints)
    rest = lines[motion_line:]
    nframes, frame_time, data_start = _parse_motion_header(rest, motion_line, source)
    rows = []
    for offset_line, line in enumerate(rest[data_start:], start=motion_line + data_start + 1):
        if not line.strip():
            continue
        values = line.split()
        if len(values) != nchannels:
            raise BvhError(
                f"frame has {len(values)} values, the hierarchy declares {nchannels} channels",
                line=offset_line,
                source=source,
            )
        try:
            row = [float(v) for v in values]
        except ValueError:
            bad = next(v for v in values if not _is_float(v))
            raise BvhError(f"non-numeric value {bad!r}", line=offset_line, source=source) from None
        if not all(math.isfinite(v) for v in row):
            raise BvhError("NaN or infinite value in frame", line=offset_line, source=source)
        rows.append(row)
        if len(rows) % _CHECK_EVERY_ROWS == 0:
            budget.check("reading the BVH motion")
        if len(rows) > nframes:
            raise BvhError(f"more frame lines than the declared {nframes}", line=offset_line, source=source)
    if len(rows) < nframes:
        raise BvhError(f"file declares {nframes} frames but holds {len(rows)} (truncated?)", source=source)
    motion = np.asarray(rows, dtype=np.float64).reshape(nframes, nchannels)
    return BvhFile(tuple(joints), frame_time, motion)


def _parse_motion_header(rest: list[str], motion_line: int, source: str | None) -> tuple[int, float, int]:
    idx = 0
    fields: dict[str, str] = {}
    while idx < len(rest) and len(fields) < 2:
        line = rest[idx].strip()
        idx += 1
        if not line:
            continue
        m = re.match(r"(Frames|Frame\s+Time)\s*:\s*(\S+)$", line, re.IGNORECASE)
        if not m:
            raise BvhError(
                f"expected 'Frames:' and 'Frame Time:', got {line[:40]!r}", line=motion_line + idx, source=source
            )
        fields["frames" if m.group(1).lower() == "frames" else "time"] = m.group(2)
    if len(fields) < 2:
        raise BvhError("MOTION section lacks 'Frames:' or 'Frame Time:' (truncated?)", source=source)
    try:
        nframes = int(fields["frames"])
        frame_time = float(fields["time"])
    except ValueError:
        raise BvhError("'Frames:' must be an integer and 'Frame Time:' a number", source=source) from None
    if nframes < 1 or not (math.isfinite(frame_time) and frame_time > 0):
        raise BvhError(f"bad frame count {nframes} or frame time {frame_time}", source=source)
    return nframes, frame_time, idx


def _check_name(name: str, line: int, source: str | None) -> None:
    """A joint name is at most MAX_NAME_CHARS printable characters (no control characters:
    they would reach logs, clients and the files we write)."""
    if len(name) > MAX_NAME_CHARS:
        raise BvhError(f"joint name has {len(name)} characters; the limit is {MAX_NAME_CHARS}", line=line,
                       source=source)
    if not name.isprintable():
        raise BvhError(f"joint name {name[:40]!r} holds a control character", line=line, source=source)


def safe_joint_name(name: str) -> str:
    """A name as a BVH token: whitespace, control characters and braces (which would split or
    end the joint when read back) become '_'; an empty name becomes '_'."""
    out = "".join("_" if (ch.isspace() or not ch.isprintable() or ch in "{}") else ch for ch in name)
    return out or "_"


def _line_at(tokens: list[tuple[str, int]], pos: int) -> int | None:
    if not tokens:
        return None
    return tokens[min(pos, len(tokens) - 1)][1]


def _is_float(v: str) -> bool:
    try:
        float(v)
        return True
    except ValueError:
        return False


def write_bvh(bvh: BvhFile) -> str:
    """Serialise a BvhFile. Values are written with 9 significant digits (float32-exact)."""
    out = ["HIERARCHY"]
    children: dict[int, list[int]] = {}
    for i, j in enumerate(bvh.joints):
        children.setdefault(j.parent, []).append(i)

    def fmt(values: Iterable[float]) -> str:
        return " ".join(_fmt(v) for v in values)

    def emit(i: int, depth: int) -> None:
        j = bvh.joints[i]
        pad = "  " * depth
        out.append(f"{pad}{'ROOT' if j.parent < 0 else 'JOINT'} {safe_joint_name(j.name)}")
        out.append(f"{pad}{{")
        out.append(f"{pad}  OFFSET {fmt(j.offset)}")
        if j.channels:
            out.append(f"{pad}  CHANNELS {len(j.channels)} {' '.join(j.channels)}")
        for c in children.get(i, []):
            emit(c, depth + 1)
        if j.end_site is not None:
            out.extend([f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET {fmt(j.end_site)}", f"{pad}  }}"])
        out.append(f"{pad}}}")

    for root in children.get(-1, []):
        emit(root, 0)
    out += ["MOTION", f"Frames: {bvh.nframes}", f"Frame Time: {_fmt(bvh.frame_time)}"]
    out.extend(fmt(row) for row in bvh.motion)
    return "\n".join(out) + "\n"


def bvh_header_and_lines(bvh: BvhFile) -> tuple[str, list[str]]:
    """The text up to and including 'Frame Time', and one motion line per frame (streaming)."""
    text = write_bvh(BvhFile(bvh.joints, bvh.frame_time, bvh.motion[:0].reshape(0, bvh.motion.shape[1])))
    return text, [" ".join(_fmt(v) for v in row) for row in bvh.motion]


def _triple(v: np.ndarray) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def _fmt(v: float) -> str:
    s = f"{float(v):.9g}"
    return "0" if s == "-0" else s


# ---------------------------------------------------------------------------------------------
# BvhFile <-> Motion


def bvh_to_motion(
    bvh: BvhFile, *, unit_scale: float = 0.01, collapse_static_root: bool = True, root_offset: str = "replace"
) -> Motion:
    """Convert to the canonical Motion (metres; local quaternions; the file's axes).

    unit_scale: metres per file unit (0.01 for centimetre files such as Bandai-Namco).
    collapse_static_root: a root that has exactly one child and no end site (Bandai's
    `joint_Root`) is folded into that child per frame, so joint 0 is the hips that move.
    Offsets of joints with position channels come from the first frame (Blender's rule: the
    channels replace the OFFSET); the skeleton is fixed, so varying bone lengths are not kept.
    root_offset: 'replace' (Blender) or 'add': the root's position channels are added to its
    OFFSET, for exporters that keep the hip height there (motioncore.import_conventions
    decides which from where the feet meet the floor).
    """
    if root_offset not in ("replace", "add"):
        raise ValueError(f"root_offset must be 'replace' or 'add', got {root_offset!r}")
    if sum(1 for j in bvh.joints if j.parent < 0) != 1:
        raise BvhError("only single-root hierarchies are supported")
    nframes, njoints = bvh.nframes, len(bvh.joints)
    local_pos = np.empty((nframes, njoints, 3))
    local_rot = np.empty((nframes, njoints, 4))
    for i, (j, sl) in enumerate(zip(bvh.joints, bvh.channel_slices, strict=False)):
        values = bvh.motion[:, sl]
        local_pos[:, i] = np.asarray(j.offset)
        add = root_offset == "add" and j.parent < 0
        for axis, name in enumerate(_POSITION_CHANNELS):
            if name in j.channels:
                local_pos[:, i, axis] = values[:, j.channels.index(name)] + (j.offset[axis] if add else 0.0)
        rot_channels = [c for c in j.channels if c in _ROTATION_CHANNELS]
        if rot_channels:
            order = "".join(c[0] for c in rot_channels)
            missing = [a for a in "XYZ" if a not in order]
            angles = np.stack([values[:, j.channels.index(c)] for c in rot_channels], axis=-1)
            if missing:  # fewer than 3 rotation channels: pad with zero angles
                order += "".join(missing)
                angles = np.concatenate([angles, np.zeros((nframes, len(missing)))], axis=-1)
            local_rot[:, i] = euler_to_quat(angles, order)
        else:
            local_rot[:, i] = [1.0, 0.0, 0.0, 0.0]
    local_pos *= unit_scale
    names = [j.name for j in bvh.joints]
    parents = [j.parent for j in bvh.joints]
    end_sites = {i: np.asarray(j.end_site) * unit_scale for i, j in enumerate(bvh.joints) if j.end_site}

    children_of_root = [i for i, p in enumerate(parents) if p == 0]
    if collapse_static_root and len(children_of_root) == 1 and 0 not in end_sites and njoints > 1:
        child = children_of_root[0]
        # child world = root transform applied to the child's local transform
        root_rot, root_pos = local_rot[:, 0], local_pos[:, 0]
        local_pos[:, child] = root_pos + quat_rotate(root_rot, local_pos[:, child])
        local_rot[:, child] = quat_mul(root_rot, local_rot[:, child])
        keep = [i for i in range(njoints) if i != 0]
        remap = {old: new for new, old in enumerate(keep)}
        names = [names[i] for i in keep]
        parents = [remap.get(parents[i], -1) for i in keep]
        end_sites = {remap[k]: v for k, v in end_sites.items() if k in remap}
        local_pos, local_rot = local_pos[:, keep], local_rot[:, keep]

    skeleton = Skeleton(tuple(names), tuple(parents), local_pos[0].copy(), end_sites)
    skeleton.offsets[0] = 0.0
    return Motion(skeleton, local_rot, local_pos[:, 0].copy(), fps=1.0 / bvh.frame_time)


def motion_to_bvh(motion: Motion, *, unit_scale: float = 1.0, order: str = "ZXY") -> BvhFile:
    """The BVH form we write: root position + rotation channels, rotation channels elsewhere.

    unit_scale: file units per metre (1.0 writes metres, 100.0 centimetres).
    """
    sk = motion.skeleton
    joints = []
    rot_names = tuple(f"{a}rotation" for a in order)
    for i, (name, parent) in enumerate(zip(sk.joint_names, sk.parents, strict=False)):
        offset = (0.0, 0.0, 0.0) if parent < 0 else _triple(np.asarray(sk.offsets[i]) * unit_scale)
        channels = (_POSITION_CHANNELS + rot_names) if parent < 0 else rot_names
        end = sk.end_sites.get(i)
        joints.append(BvhJoint(name, parent, offset, channels, None if end is None else _triple(end * unit_scale)))
    angles = quat_to_euler(motion.rotations, order)  # (T, J, 3)
    columns = []
    for i, parent in enumerate(sk.parents):
        if parent < 0:
            columns.append(np.asarray(motion.root_positions, dtype=np.float64) * unit_scale)
        columns.append(angles[:, i])
    return BvhFile(tuple(joints), 1.0 / motion.fps, np.concatenate(columns, axis=1))
