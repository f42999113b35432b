"""The benchmark script runs end to end (its quick mode) and its figures are consistent.

No timing is asserted here (speed targets live in benchmarks/); what is checked is that the
script still runs against the package and that the accuracy it reports holds: both
engines reach the accuracy the target asks for, the side-by-side HDC step chooses as the
one-by-one candidates do.
"""

import json
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.mark.slow
def test_run_all_quick(tmp_path, capsys):
    sys.path.insert(0, str(BENCH))
    try:
        import run_all
    finally:
        sys.path.remove(str(BENCH))
    out = tmp_path / "bench.json"
    assert run_all.main(["--quick", "--skip", "paper", "campaign", "capture",
                         "sweep_overhead", "sweep_memory", "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    for r in res["closed_loop"]:
        assert r["ours_error"] <= run_all.ERROR_GOAL and r["ours_drift"] <= run_all.DRIFT_GOAL
        assert r["mujoco_error"] <= run_all.ERROR_GOAL
        assert r["mujoco_drift"] <= run_all.DRIFT_GOAL
        assert r["mujoco_error_only_step_s"] >= r["mujoco_step_s"]
    hdc = res["hdc"]
    assert hdc["same_choice"] and hdc["distance_gap_m"] < 1e-8
    assert hdc["screen_gap_m"] < 1e-6
    assert set(res["chains"]) == {str(n) for n in run_all.CHAINS}
