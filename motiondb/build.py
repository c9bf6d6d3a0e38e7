"""Building the motion database from BVH files.

The build is deterministic and versioned by a content hash of every input file (BVH, labels,
captions) and of this builder's format, so rebuilding an unchanged source is a no-op. Files that
cannot be read are skipped with a reason naming the file (and line); the build fails only when
nothing was read, or when the files do not share one skeleton (the error names both).

Import conventions (up axis, unit, root OFFSET rule, bind-pose frames, joint roles) are
decided once per folder from a few sampled files (motioncore.import_conventions), or taken
from the joint map (`joints.yaml` beside the files, or `--joint-map FILE`:
motiondb.joint_map), and recorded in meta.json's "import" with a reason for each.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np

from motioncore import CANONICAL_FPS
from motioncore.bvh import BvhError, read_bvh
from motioncore.contacts import ANKLE_HEIGHT_THRESHOLD_M, TOE_HEIGHT_THRESHOLD_M, foot_contacts
from motioncore.import_conventions import (
    ImportConventions,
    decide_conventions,
    drop_leading_frames,
    leading_bind_pose_frames,
    pose_evidence,
    to_canonical,
)
from motioncore.joint_roles import RoleError, few, find_roles, role_indices, role_names
from motioncore.resample import resample_motion
from motioncore.skeleton import Skeleton, motion_positions
from motiondb.database import ARRAYS, FORMAT, open_database
from motiondb.gait_speeds import gait_speed_table
from motiondb.joint_map import JOINT_MAP_FILE, load_joint_map
from motiondb.sources import ClipSource, SourceListing

log = logging.getLogger(__name__)

BUILDER_VERSION = "1"
# Two files share a skeleton when names and parents agree and rest offsets differ by < 1 cm.
OFFSET_TOLERANCE_M = 0.01
# Frame rates this close to 30 fps (Bandai writes 0.0333333 s) are taken as 30 fps exactly.
FPS_TOLERANCE = 1e-3
SAMPLED_FILES = 3  # files read first to decide the folder's conventions
FLOOR_WARNING_M = 0.1  # a file whose lowest foot is farther than this from height 0 is named


class BuildError(RuntimeError):
    """The build cannot produce a database (nothing readable, or mixed skeletons)."""


@dataclass
class BuildResult:
    summary: dict
    up_to_date: bool


def source_version(listing: SourceListing, overrides: dict | None = None) -> str:
    """Content hash of the inputs: every clip's BVH and label bytes plus the builder format,
    the import overrides and the attributions (the last two only where they are not the
    default, so a database of the Bandai files keeps its version)."""
    h = hashlib.sha256(f"storymotion-db/{FORMAT}/{BUILDER_VERSION}".encode())
    from motiondb.sources import BANDAI_ATTRIBUTION

    extra = {"overrides": overrides or {},
             "terms": {d: a for d, a in listing.attributions.items() if a != BANDAI_ATTRIBUTION}}
    if extra["overrides"] or extra["terms"]:
        h.update(json.dumps(extra, sort_keys=True).encode())
    for clip in listing.clips:
        h.update(clip.name.encode())
        h.update(json.dumps([clip.content, clip.style, list(clip.captions)]).encode())
        h.update(hashlib.sha256(clip.path.read_bytes()).digest())
    return h.hexdigest()[:16]


def _load_clip(clip: ClipSource, conventions: ImportConventions) -> dict:
    """Read one file into float32 arrays (in a worker process); errors become a reason."""
    try:
        bvh = read_bvh(clip.path, source=clip.name)
        raw = to_canonical(bvh, conventions)
    except (BvhError, ValueError, OSError) as exc:
        return {"error": str(exc)}
    source_fps = 1.0 / bvh.frame_time
    try:
        roles = find_roles(raw.skeleton, conventions.joint_map)
    except RoleError as exc:  # not skipped: a file of another rig is an error naming both
        return {"skeleton": raw.skeleton, "role_error": str(exc)}
    try:
        feet_roles = role_indices(roles, "left_ankle", "left_toe", "right_ankle", "right_toe")
        if conventions.bind_pose_frames is None:
            dropped = leading_bind_pose_frames(motion_positions(raw), source_fps)
        else:
            dropped = min(conventions.bind_pose_frames, raw.nframes - 1)
        motion = drop_leading_frames(raw, dropped)
        if abs(motion.fps - CANONICAL_FPS) > FPS_TOLERANCE * CANONICAL_FPS:
            motion = resample_motion(motion, CANONICAL_FPS)
        if motion.nframes < 2:
            return {"error": f"{clip.name}: only {motion.nframes} frame(s), at least 2 are needed"}
        positions = motion_positions(motion)
        feet = positions[:, feet_roles]
        thresholds = np.array([ANKLE_HEIGHT_THRESHOLD_M, TOE_HEIGHT_THRESHOLD_M] * 2)
        contacts = foot_contacts(feet, CANONICAL_FPS, thresholds)
    except (ValueError, IndexError) as exc:
        return {"error": f"{clip.name}: {exc}"}
    return {
        "skeleton": motion.skeleton,
        "rotations": motion.rotations.astype(np.float32),
        "root_positions": motion.root_positions.astype(np.float32),
        "positions": positions.astype(np.float32),
        "contacts": contacts.astype(np.float32),
        "source_fps": round(source_fps, 3),
        "dropped_frames": int(dropped),
        "floor_m": float(np.percentile(feet[..., 1].min(axis=1), 5)),
        "hip_height_m": float(np.median(positions[:, roles["hips"] or 0, 1])),
    }


def folder_conventions(listing: SourceListing, overrides: dict, where: str) -> ImportConventions:
    """Decide the folder's conventions from up to SAMPLED_FILES files (first, middle, last)."""
    clips = listing.clips
    picks = sorted({0, len(clips) // 2, len(clips) - 1})[:SAMPLED_FILES] if clips else []
    evidence, problems = [], []
    for i in picks:
        try:
            evidence.append(pose_evidence(read_bvh(clips[i].path, source=clips[i].name), overrides.get("roles")))
        except (BvhError, ValueError, OSError) as exc:
            problems.append(f"{clips[i].name}: {exc}")
    if not evidence:
        if any("cannot find" in p or "joint map" in p or "is not below" in p for p in problems):
            raise BuildError(problems[0])
        return decide_conventions([], {"up_axis": "y", "unit": "cm", "root_offset": "replace", **overrides},
                                  where)
    try:
        return decide_conventions(evidence, overrides, where)
    except ValueError as exc:
        raise BuildError(f"{listing.root}: {exc}") from None


def _skeleton_difference(a: Skeleton, b: Skeleton) -> str | None:
    if a.joint_names != b.joint_names:
        extra = [n for n in b.joint_names if n not in a.joint_names]
        lacking = [n for n in a.joint_names if n not in b.joint_names]
        if not extra and not lacking:
            return "the same joints in another order"
        return (f"joints {few(extra, 4) or 'none'} instead of {few(lacking, 4) or 'none'} "
                f"({b.njoints} joints, not {a.njoints})")
    if a.parents != b.parents:
        return "a different hierarchy (parents)"
    diff = float(np.abs(np.asarray(a.offsets) - np.asarray(b.offsets)).max())
    if diff > OFFSET_TOLERANCE_M:
        return f"bone offsets differing by up to {diff:.3f} m"
    return None


def _check_one_skeleton(loaded: list[tuple[ClipSource, dict]]) -> None:
    """BuildError naming both (or all) skeletons when the files do not share one; the first
    file's skeleton is not taken as right because it came first, nor the largest group."""
    groups: list[tuple[Skeleton, list[tuple[ClipSource, dict]]]] = []
    for clip, result in loaded:
        for sk, members in groups:
            if _skeleton_difference(sk, result["skeleton"]) is None:
                members.append((clip, result))
                break
        else:
            groups.append((result["skeleton"], [(clip, result)]))
    if len(groups) == 1:
        failed = [r for _, r in loaded if "role_error" in r]
        if failed:
            raise BuildError(f"{loaded[0][0].name}: {failed[0]['role_error']}")
        return
    first_sk, first = groups[0]
    parts = []
    for sk, members in groups[1:]:
        why = _skeleton_difference(first_sk, sk)
        names = few([c.name for c, _ in members], 3)
        parts.append(f"{len(members)} file(s) like {names} ({why})")
    raise BuildError(
        f"the source mixes skeletons: {len(first)} file(s) like {few([c.name for c, _ in first], 3)} "
        f"({first_sk.njoints} joints: {few(list(first_sk.joint_names), 4)}) and {'; '.join(parts)}. "
        "Build one database per skeleton (one folder each)."
    )


def _import_report(conventions: ImportConventions, loaded: list[tuple[ClipSource, dict]],
                   joint_map_file: Path | None) -> dict:
    """meta.json's "import": each choice, its reason, what was measured."""
    skeleton = loaded[0][1]["skeleton"]
    roles = role_names(skeleton, find_roles(skeleton, conventions.joint_map))
    fps: dict[str, int] = {}
    for _, r in loaded:
        fps[f"{r['source_fps']:g}"] = fps.get(f"{r['source_fps']:g}", 0) + 1
    dropped = [(c.name, r["dropped_frames"]) for c, r in loaded if r["dropped_frames"]]
    off_floor = [c.name for c, r in loaded if abs(r["floor_m"]) > FLOOR_WARNING_M]
    return {
        "source_fps": fps,
        "up_axis": conventions.up_axis,
        "unit": conventions.unit,
        "root_offset": conventions.root_offset,
        "bind_pose": {"files": len(dropped), "frames": sum(n for _, n in dropped),
                      "examples": [n for n, _ in dropped[:3]]},
        "roles": roles,
        "joint_map": conventions.joint_map,
        "joint_map_file": str(joint_map_file) if joint_map_file else None,
        "hip_height_m": round(float(np.median([r["hip_height_m"] for _, r in loaded])), 3),
        "floor_height_m": round(float(np.median([r["floor_m"] for _, r in loaded])), 3),
        "off_floor": {"files": len(off_floor), "examples": off_floor[:3]},
        "reasons": conventions.reasons,
    }


def build_database(
    listing: SourceListing, out: Path, *, workers: int | None = None, force: bool = False,
    joint_map: Path | None = None,
) -> BuildResult:
    """Build (or find up to date) the database for a source listing into `out`.

    joint_map: a joints.yaml of import overrides (default: joints.yaml in the source folder).
    """
    started = time.perf_counter()
    out = Path(out)
    if joint_map is None and (listing.root / JOINT_MAP_FILE).is_file():
        joint_map = listing.root / JOINT_MAP_FILE
    try:
        overrides = load_joint_map(joint_map) if joint_map is not None else {}
    except ValueError as exc:
        raise BuildError(str(exc)) from None
    version = source_version(listing, overrides)
    meta_file = out / "meta.json"
    if not force and meta_file.exists():
        try:
            existing = json.loads(meta_file.read_text())
        except ValueError:
            existing = {}
        if existing.get("version") == version and existing.get("format") == FORMAT:
            summary = open_database(out).summary()
            summary.update(up_to_date=True, build_s=round(time.perf_counter() - started, 3))
            return BuildResult(summary, up_to_date=True)

    workers = workers or max(1, min(os.cpu_count() or 1, 8))
    conventions = folder_conventions(listing, overrides, joint_map.name if joint_map else JOINT_MAP_FILE)
    skipped = list(listing.skipped)
    loaded: list[tuple[ClipSource, dict]] = []
    load = partial(_load_clip, conventions=conventions)
    with ProcessPoolExecutor(max_workers=workers) as pool:
        chunk = max(1, min(16, len(listing.clips) // (4 * workers)))
        for clip, result in zip(listing.clips, pool.map(load, listing.clips, chunksize=chunk), strict=False):
            if "error" in result:
                skipped.append({"file": clip.name, "reason": result["error"]})
            else:
                loaded.append((clip, result))
    if not loaded:
        raise BuildError(f"no readable BVH file in {listing.root}; skipped: {skipped[:5]}")
    _check_one_skeleton(loaded)
    reference = loaded[0][1]["skeleton"]
    report = _import_report(conventions, loaded, joint_map)

    clips_meta = []
    start = 0
    for clip_id, (clip, result) in enumerate(loaded):
        n = result["rotations"].shape[0]
        clips_meta.append(
            {
                "id": clip_id,
                "name": clip.name,
                "dataset": clip.dataset,
                "content": clip.content,
                "style": clip.style,
                "captions": list(clip.captions),
                "start": start,
                "nframes": int(n),
            }
        )
        start += n

    tmp = out.with_name(out.name + ".building")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    for name in ARRAYS:
        np.save(tmp / f"{name}.npy", np.concatenate([r[name] for _, r in loaded], axis=0))
    roots = np.concatenate([r["root_positions"] for _, r in loaded], axis=0)
    contacts = np.concatenate([r["contacts"] for _, r in loaded], axis=0)
    meta = {
        "format": FORMAT,
        "version": version,
        "fps": CANONICAL_FPS,
        "nframes": start,
        "skeleton": reference.to_dict(),
        "clips": clips_meta,
        "skipped": skipped,
        "licences": listing.licences,
        "attributions": listing.attributions,
        "attribution": " ".join(dict.fromkeys(listing.attributions[c.dataset] for c, _ in loaded)),
        "import": report,
        "gait_speeds": gait_speed_table(clips_meta, roots, CANONICAL_FPS, contacts),
        "source": str(listing.root),
        "built_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    (tmp / "meta.json").write_text(json.dumps(meta, indent=1))
    # Derived artifacts of services (indexes, checkpoints) belong to the old version: replace all.
    if out.exists():
        shutil.rmtree(out)
    tmp.rename(out)
    summary = open_database(out).summary()
    summary.update(up_to_date=False, build_s=round(time.perf_counter() - started, 3))
    return BuildResult(summary, up_to_date=False)
