"""Progress of long runs: the integrator's share of the span, a stage's share of the bar."""

import numpy as np
import pytest

from reactionless import builtin_model
from reactionless.planning import RunContext, run_strategy
from reactionless.simulation import IntegratorSettings
from reactionless.simulation.integrators import PROGRESS_STEP, integrate

PAPER_Q0 = [0.3803, -0.6198, 1.2867]


def test_integrate_reports_the_share_of_its_span_at_the_breakpoints():
    seen = []
    t_out = np.linspace(2.0, 6.0, 41)
    cuts = np.linspace(2.0, 6.0, 2001)[1:-1]  # 1999 breakpoints, far more than reports
    traj = integrate(lambda t, y: -y, np.ones(2), t_out, IntegratorSettings(),
                     breakpoints=cuts, progress=seen.append)
    assert traj.status == "completed"
    np.testing.assert_allclose(traj.y[-1], np.exp(-4.0), rtol=1e-9)
    assert seen[-1] == 1.0 and seen[0] > 0.0
    assert all(b > a for a, b in zip(seen, seen[1:], strict=False))
    assert np.diff(seen[:-1]).min() >= PROGRESS_STEP - 1e-12
    assert len(seen) <= 1 / PROGRESS_STEP + 2
    # without breakpoints: one report, at the end
    once = []
    integrate(lambda t, y: -y, np.ones(2), t_out, IntegratorSettings(), progress=once.append)
    assert once == [1.0]


def test_within_maps_a_stages_progress_onto_its_share():
    seen = []
    ctx = RunContext(progress=lambda f, m: seen.append((f, m)))
    part = ctx.within(0.7, 0.9)
    part.report(0.0, "a")
    part.report(0.5, "b")
    part.report(2.0, "c")  # clipped to the stage's end
    assert seen == [(0.7, "a"), (pytest.approx(0.8), "b"), (pytest.approx(0.9), "c")]
    assert RunContext().within(0.2, 0.4).progress is None


def test_a_tracked_reference_reports_the_simulated_time():
    model = builtin_model("paper-planar3")
    seen = []
    ctx = RunContext(progress=lambda f, m: seen.append((f, m)))
    r = run_strategy(model, model.state(PAPER_Q0), "joint-space",
                     {"q_final": [0.1, -0.2], "duration": 8.0}, ctx)
    assert r.status == "completed"
    tracking = [(f, m) for f, m in seen if m.startswith("tracking in full dynamics")]
    # computed torque restarts the integrator at each knot of the reference (0.2 s apart)
    assert len(tracking) > 10
    fractions = [f for f, _ in tracking]
    assert fractions == sorted(fractions) and fractions[-1] == 1.0
    assert tracking[-1][1] == "tracking in full dynamics: t = 8 of 8 s"
