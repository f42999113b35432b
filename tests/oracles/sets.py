"""The seeded capture cases of benchmarks/capture_sets.py, for tests that replay one."""

import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"


def benchmark_case(arm_name: str, seed: int, index: int, distance=None):
    """``(arm, case)``: benchmarks/arms.py's arm and case ``index`` of its set of ``seed``.

    ``distance``: the set's ``(lo, hi)`` target band in m (None: anywhere in the limits).
    """
    sys.path.insert(0, str(BENCH))
    try:
        import arms
        import capture_sets
    finally:
        sys.path.remove(str(BENCH))
    arm = arms.arm(arm_name)
    return arm, capture_sets.cases(arm, seed=seed, count=index + 1, distance=distance)[index]
