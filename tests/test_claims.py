"""``evaluate_claims`` on hand-made results: every claim holds, then each check fails alone.

The fake results carry only what the function reads: ``metrics``, the hdc run's first
end-effector position and its ``primitive_sequence`` (planning-step lengths).
"""

import copy
from dataclasses import dataclass, field

import numpy as np
import pytest

from reactionless.experiments.paper import evaluate_claims

TARGET = [2.8, -0.5]  # m


@dataclass
class Fake:
    metrics: dict
    ee_position: np.ndarray = field(default_factory=lambda: np.array([[0.8, -0.5, 0.0]]))
    info: dict = field(default_factory=dict)


def steps(lengths):
    t, out = 0.0, []
    for d in lengths:
        out.append({"t_start_s": t, "t_best_s": t + d})
        t += d
    return out


def holding():
    """Results for which all four claims hold (the hdc run starts 2 m from the target)."""
    return {
        "hdc": Fake({"min_position_error_m": 0.3, "captured": False, "status": "stalled",
                     "primitive_switches": 5, "max_torque_jump_nm": 4.0,
                     "max_base_angular_velocity_change_rad_s": 0.02},
                    info={"primitive_sequence": steps([5.0, 4.0, 1.0, 0.5])}),
        "task_space": Fake({"status": "singular", "singular_time_s": 24.0,
                            "plan_stop_time_s": 24.0, "plan_final_singularity_index": 5.0,
                            "singularity_threshold": 5.0}),
        "hybrid": Fake({"captured": True, "status": "captured", "capture_time_s": 18.7,
                        "final_position_error_m": 0.009, "min_singularity_index": 8.0,
                        "singularity_threshold": 5.0, "max_torque_jump_nm": 1.0,
                        "max_base_angular_velocity_change_rad_s": 0.01,
                        "base_attitude_change_rad": 0.006}),
        "gjm": Fake({"captured": True, "status": "captured", "capture_time_s": 18.4,
                     "base_attitude_change_rad": 0.16}),
    }


def test_every_claim_holds_on_results_made_to_hold():
    claims = evaluate_claims(holding(), target=TARGET)
    assert list(claims) == ["1_hdc", "2_task_space", "3_hybrid", "4_gjm"]
    for key, c in claims.items():
        assert c["holds"], (key, [ch for ch in c["checks"] if not ch["holds"]])
        assert all(ch["holds"] for ch in c["checks"])
    one = claims["1_hdc"]["checks"][0]["numbers"]
    assert one["start_distance_m"] == pytest.approx(2.0)
    assert claims["3_hybrid"]["checks"][3]["numbers"]["ratio"] == pytest.approx(0.5)
    assert claims["4_gjm"]["checks"][1]["numbers"]["ratio"] == pytest.approx(0.16 / 0.006)


def set_metric(run, key, value):
    def change(results):
        results[run].metrics[key] = value
    return change


def set_steps(lengths):
    def change(results):
        results["hdc"].info["primitive_sequence"] = steps(lengths)
    return change


# (claim, index of the check that fails, change); each change breaks exactly one check
FAILURES = [
    ("1_hdc", 0, set_metric("hdc", "min_position_error_m", 1.1)),  # 0.5 x 2 m = 1 m
    ("1_hdc", 1, set_metric("hdc", "captured", True)),
    ("1_hdc", 2, set_steps([0.5, 1.0, 4.0, 5.0])),  # steps get longer
    ("1_hdc", 2, set_steps([])),  # no planning step at all
    ("2_task_space", 0, set_metric("task_space", "status", "timeout")),
    ("2_task_space", 1, set_metric("task_space", "plan_final_singularity_index", 26.0)),
    ("2_task_space", 2, set_metric("task_space", "plan_stop_time_s", 12.75)),
    ("3_hybrid", 0, set_metric("hybrid", "captured", False)),
    ("3_hybrid", 1, set_metric("hybrid", "min_singularity_index", 4.9)),
    ("3_hybrid", 3, set_metric("hybrid", "max_base_angular_velocity_change_rad_s", 0.0121)),
    ("4_gjm", 0, set_metric("gjm", "captured", False)),
    ("4_gjm", 1, set_metric("gjm", "base_attitude_change_rad", 0.059)),  # 9.8x
]


@pytest.mark.parametrize("claim, index, change", FAILURES)
def test_one_failing_check_flips_its_claim(claim, index, change):
    results = copy.deepcopy(holding())
    change(results)
    claims = evaluate_claims(results, target=TARGET)
    assert not claims[claim]["holds"]
    failed = [(key, i) for key, c in claims.items()
              for i, ch in enumerate(c["checks"]) if not ch["holds"]]
    assert failed == [(claim, index)]
    for key, c in claims.items():
        assert c["holds"] == (key != claim)


def test_hybrid_torques_no_smoother_than_hdcs_fail_two_claims():
    """The torque-jump comparison is checked in claims 1 and 3."""
    results = copy.deepcopy(holding())
    results["hybrid"].metrics["max_torque_jump_nm"] = 4.0
    claims = evaluate_claims(results, target=TARGET)
    assert not claims["1_hdc"]["holds"] and not claims["3_hybrid"]["holds"]
    assert claims["2_task_space"]["holds"] and claims["4_gjm"]["holds"]


def test_a_three_dimensional_target_and_the_boundaries():
    results = copy.deepcopy(holding())
    results["task_space"].metrics["plan_stop_time_s"] = 20.0  # exactly 5 s early: holds
    results["task_space"].metrics["status"] = "rate_limit"  # the watch guarding S: holds
    results["hybrid"].metrics["max_base_angular_velocity_change_rad_s"] = 0.012  # 0.6
    claims = evaluate_claims(results, target=[2.8, -0.5, 0.0])
    assert all(c["holds"] for c in claims.values())
