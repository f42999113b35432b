"""The hybrid's switch from the HDC stage to the task-space stage (Sec. IV).

With ``smooth_transition`` (the default) the task-space quintic (17) starts with the
end-effector velocity the arm has at the switch (``xdot_I != 0``), so the stage-2 reference
continues the HDC stage's motion; without it the quintic starts from rest and the
reference rate jumps. Reference rates are read back from the recorded PD torque of (14),
``qd_d = qd + (tau - kp (q_d - q)) / kd``; each stage's values are extrapolated from its
own side to the switch time (quadratically; the switch sample belongs to stage 1).
"""

import numpy as np
import pytest

from reactionless import builtin_model
from reactionless.dynamics import generalized_jacobian
from reactionless.planning import RunContext, run_strategy

PAPER_Q0 = [-1.3, 2.9, 2.6]  # rad
TARGET = [2.8, -0.5]  # m
KP, KD = 49.0, 14.0
CTX = RunContext(tracking="pd", kp=KP, kd=KD, output_dt=0.05)


@pytest.fixture(scope="module")
def model():
    return builtin_model("paper-planar3")


def hybrid(model, smooth):
    return run_strategy(model, model.state(PAPER_Q0), "hybrid",
                        {"target": TARGET, "primitive_speed": 0.4,
                         "smooth_transition": smooth}, CTX)


@pytest.fixture(scope="module")
def smooth(model):
    return hybrid(model, True)


@pytest.fixture(scope="module")
def abrupt(model):
    return hybrid(model, False)


class Switch:
    """A hybrid run's values on both sides of its stage switch."""

    def __init__(self, model, r):
        self.model = model
        self.t_s = r.info["stage_switch_time_s"]
        self.k = int(np.argmin(np.abs(r.t - self.t_s)))
        assert r.t[self.k] == pytest.approx(self.t_s, abs=1e-9)
        self.r = r
        self.q_ref = r.series["q_ref"]
        self.qd_ref = r.qd + (r.tau - KP * (self.q_ref - r.q)) / KD

    def before(self, x):
        """Stage 1's value at the switch, extrapolated from the three samples before it."""
        k = self.k
        return 3.0 * x[k - 1] - 3.0 * x[k - 2] + x[k - 3]

    def after(self, x):
        """Stage 2's value at the switch, extrapolated from its first three samples."""
        k = self.k
        return 3.0 * x[k + 1] - 3.0 * x[k + 2] + x[k + 3]

    def planned_ee_velocity(self):
        """``J_g qd_d`` (3,) along the reference: [vx, vy] m/s, omega_z rad/s."""
        return np.array([generalized_jacobian(self.model, self.model.state(q)) @ qd
                         for q, qd in zip(self.q_ref, self.qd_ref, strict=True)])

    def actual_ee_velocity(self):
        """``J_g qd`` at the switch: the end-effector twist of the run (zero momentum)."""
        k = self.k
        return generalized_jacobian(self.model, self.model.state(self.r.q[k])) @ self.r.qd[k]


def test_the_runs_switch_stages_in_the_hdc_stage_window(smooth, abrupt):
    for r in (smooth, abrupt):
        assert r.info["stage_switch_time_s"] == pytest.approx(10.0, abs=1e-6)
        assert r.status == "captured"


def test_smooth_switch_continues_the_reference_rates(model, smooth):
    sw = Switch(model, smooth)
    rate = np.abs(sw.before(sw.qd_ref)).max()
    assert rate > 0.2  # HDC moves at 0.4 rad/s: there is a motion to continue
    # they differ by the PD tracking error of the rates (about 5e-3 rad/s here)
    np.testing.assert_allclose(sw.after(sw.qd_ref), sw.before(sw.qd_ref), atol=0.02)


def test_smooth_switch_continues_the_joint_reference(model, smooth):
    """Stage 2 starts at the measured state; stage 1's reference is one tracking error
    away from it."""
    sw = Switch(model, smooth)
    k = sw.k
    np.testing.assert_allclose(sw.after(sw.q_ref), smooth.q[k], atol=1e-3)
    np.testing.assert_allclose(sw.q_ref[k], smooth.q[k], atol=0.01)
    np.testing.assert_allclose(sw.after(sw.q_ref), sw.before(sw.q_ref), atol=0.01)


def test_smooth_switch_starts_stage_2_with_the_end_effector_velocity(model, smooth):
    sw = Switch(model, smooth)
    v_end_1 = sw.actual_ee_velocity()
    assert np.linalg.norm(v_end_1[:2]) > 0.02  # m/s
    v_start_2 = sw.after(sw.planned_ee_velocity())
    np.testing.assert_allclose(v_start_2[:2], v_end_1[:2], atol=1e-4)


def test_without_the_smooth_transition_the_reference_rate_jumps(model, abrupt):
    sw = Switch(model, abrupt)
    jump = np.abs(sw.after(sw.qd_ref) - sw.before(sw.qd_ref)).max()
    assert jump > 0.2  # rad/s: stage 2's quintic starts from rest
    np.testing.assert_allclose(sw.after(sw.qd_ref), 0.0, atol=1e-3)
    v_start_2 = sw.after(sw.planned_ee_velocity())
    assert np.linalg.norm(sw.actual_ee_velocity()[:2] - v_start_2[:2]) > 0.1
