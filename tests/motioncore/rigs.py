"""The synthetic rigs of the tests: motioncore.synthetic_rigs (shared with the story benchmark)."""

from motioncore.synthetic_rigs import BENCHMARK_RIGS, synthetic_rig

__all__ = ["BENCHMARK_RIGS", "synthetic_rig"]
