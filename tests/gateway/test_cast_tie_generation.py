"""The story's ties kept on the generated clock, through the real pipeline (gateway.pipeline.cast_ties).

Ben is made late on purpose (his first stand planned 2 s longer than the cast's plan says, as a
walk that took 2 s more than planned would make him): at the meeting Anna, ahead, stands until
he is there, and their hips stay apart.
"""

from __future__ import annotations

import pytest

from gateway.pipeline.cast import CastGenerator, CastOutcome, CharacterRun
from gateway.pipeline.cast_ties import TIE_TOLERANCE_FRAMES, segment_starts
from gateway.validation import check_request
from motioncore import CANONICAL_FPS
from proto.v1.cast import MIN_HIP_SEPARATION_M, CastPlan
from proto.v1.gateway import GenerateRequest
from proto.v1.plan import Plan

STORY = "Anna walks to the fountain. Ben walks to Anna and bows to her. Then they meet at the gate."
LATE_S = 2.0


def _later(plan: Plan, seconds: float) -> Plan:
    """`plan` with its first segment `seconds` longer and every later one that much later."""
    first, *rest = plan.segments
    segments = [first.model_copy(update={"end_s": first.end_s + seconds})]
    segments += [s.model_copy(update={"start_s": s.start_s + seconds, "end_s": s.end_s + seconds}) for s in rest]
    return plan.model_copy(update={"segments": segments, "duration_s": plan.duration_s + seconds})


class LateBen(CastGenerator):
    """Ben's first pass runs LATE_S behind the cast's plan; `ties` False: no tie kept on the clock."""

    ties = True

    def _first_pass(self, index: int, plan: Plan) -> CharacterRun:
        return super()._first_pass(index, _later(plan, LATE_S) if index == 1 else plan)

    def _keep_ties(self, runs: list[CharacterRun]) -> None:
        if self.ties:
            super()._keep_ties(runs)


@pytest.fixture(scope="module")
def tied(real_pipeline) -> tuple[GenerateRequest, CastPlan]:
    request = GenerateRequest(story=STORY, scene_name="park", seed=0, format="json")
    cast = check_request(real_pipeline, request).plan
    assert isinstance(cast, CastPlan) and any(i.kind == "meet" for i in cast.interactions)
    return request, cast


def _gate_walk(plan: Plan) -> int:
    return next(k for k, s in enumerate(plan.segments) if s.kind == "locomotion" and s.location == "gate")


def _gate_walk_starts(outcome: CastOutcome) -> list[int]:
    """Each character's first frame (30 fps) of its walk to the meeting place, as generated."""
    return [segment_starts(run.picks)[_gate_walk(run.plan)] for run in outcome.runs]


def test_the_one_ahead_stands_at_the_tie_until_the_late_one_is_there(real_pipeline, tied) -> None:
    request, cast = tied
    anna_plan, ben_plan = (m.plan for m in cast.characters)
    planned = round((ben_plan.segments[_gate_walk(ben_plan)].start_s
                     - anna_plan.segments[_gate_walk(anna_plan)].start_s) * CANONICAL_FPS)  # Ben sets off after her
    late = LateBen(real_pipeline, request, cast)
    late.ties = False
    unsynced = late.generate()
    anna, ben = _gate_walk_starts(unsynced)
    assert ben - anna - planned >= LATE_S * CANONICAL_FPS - 2 * TIE_TOLERANCE_FRAMES  # left alone, Ben is late

    outcome = LateBen(real_pipeline, request, cast).generate()
    anna, ben = _gate_walk_starts(outcome)
    assert abs(ben - anna - planned) <= TIE_TOLERANCE_FRAMES  # the meeting's walks start as planned
    assert outcome.tie_waits >= 1 and outcome.regenerations >= outcome.tie_waits
    stands = [s for s in outcome.runs[0].plan.segments if "Anna stands" in (s.source or "")]
    assert stands and stands[0].action == "stand" and "until Ben is there" in (stands[0].source or "")
    assert outcome.spacing.close_frames == 0
    assert outcome.spacing.min_hip_distance_m is not None and outcome.spacing.min_hip_distance_m >= MIN_HIP_SEPARATION_M
