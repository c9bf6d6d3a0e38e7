"""The story benchmark's retargeted rows: each story also delivered on synthetic rigs made in
code from the database skeleton (motioncore.synthetic_rigs.BENCHMARK_RIGS: legs +20 %, legs
-10 % with a root on the floor, an A-pose rest), sent inline as BVH through the production
route (GenerateRequest.rig), and scored on the rig's own BVH.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from motioncore.bvh import motion_to_bvh, write_bvh
from motioncore.skeleton import Motion
from motioncore.synthetic_rigs import BENCHMARK_RIGS, synthetic_rig
from proto.v1.gateway import GenerateRequest
from proto.v1.rig import RigSpec

if TYPE_CHECKING:
    from gateway.pipeline.orchestrator import Pipeline

DATABASE = "database"  # the row of the database skeleton itself (no retargeting)
RIG_ROWS = (DATABASE, *BENCHMARK_RIGS)


def parse_rigs(text: str) -> tuple[str, ...]:
    """Rig rows from a comma list ('all': every one); ValueError naming the unknown ones."""
    names = RIG_ROWS if text.strip() == "all" else tuple(n.strip() for n in text.split(",") if n.strip())
    unknown = [n for n in names if n not in RIG_ROWS]
    if unknown or not names:
        raise ValueError(f"unknown rig {', '.join(unknown) or '(none given)'}; rigs: all, {', '.join(RIG_ROWS)}")
    return names


def rig_spec(pipeline: Pipeline, name: str) -> RigSpec | None:
    """The inline BVH RigSpec of a benchmark rig (None for the database's own row)."""
    if name == DATABASE:
        return None
    if pipeline.db.rig is None:
        raise ValueError("the database has no humanoid rig to make benchmark rigs from")
    rig = synthetic_rig(pipeline.db.rig, **BENCHMARK_RIGS[name])
    zero = np.tile([1.0, 0.0, 0.0, 0.0], (1, rig.skeleton.njoints, 1))
    return RigSpec(bvh=write_bvh(motion_to_bvh(Motion(rig.skeleton, zero, rig.rest_root[None]), unit_scale=100.0)))


def rig_foot_rest_heights(pipeline: Pipeline, request: GenerateRequest, db_feet: list[str], db_rest: np.ndarray,
                          rig_feet: list[str]) -> np.ndarray:
    """(F,) planted heights of the rig's foot joints (by name, in `rig_feet`'s order), metres:
    the database foot joint each is retargeted from (db_feet, db_rest: the benchmark's own
    measure), raised by what the rig's planted ankle stands over the database's."""
    rt = pipeline.retargeter(request)  # the generation's own (cached per rig)
    if rt is None:
        raise ValueError("the request has no rig")
    names_t, names_s = rt.target.skeleton.joint_names, rt.source.skeleton.joint_names
    ankles = {leg.end for leg in rt.target_body.legs}
    out = []
    for name in rig_feet:
        j = names_t.index(name)
        source = int(rt.mapped[j])
        if source < 0 or names_s[source] not in db_feet:
            raise ValueError(f"the rig's foot joint {name} is not retargeted from a database foot joint")
        raise_m = rt.target_ankle_m - rt.source_ankle_m if j in ankles else 0.0
        out.append(float(db_rest[db_feet.index(names_s[source])]) + raise_m)
    return np.asarray(out)
