"""Strategy ``joint-trajectory``: a joint profile tracked by PD (14) or prescribed exactly.

This is the motion of ReDySim's examples: ``q(t)`` from the initial joints to ``q_final``
along a ``cycloidal`` (or ``quintic``) profile over ``duration`` seconds, then held.
With ``tracking = "prescribed"`` the joints follow the profile exactly and the base floats
(inverse dynamics gives the torques); with ``"pd"`` the PD law tracks it in forward
dynamics, with ``"computed-torque"`` computed torque (the profile's accelerations fed
forward; the profile is not reactionless, so the base is left to react). This strategy's
own ``tracking`` replaces ``[control] tracking``.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Literal

import numpy as np
import pydantic

from reactionless.control import PointToPoint
from reactionless.math import as_vector
from reactionless.planning.base import RunContext, StrategyParams, register
from reactionless.simulation import Q_REF, simulate


class JointTrajectoryParams(StrategyParams):
    """Parameters of ``joint-trajectory``.

    Attributes
    ----------
    q_final : list of float
        Final joint angles (n,), rad.
    duration : float
        Profile duration, s (> 0).
    profile : {"cycloidal", "quintic"}
    tracking : {"pd", "computed-torque", "prescribed"}
        PD (14) with ``[control]``'s gains, computed torque (the profile's accelerations
        fed forward), or the profile prescribed exactly.
    """

    q_final: list[float]
    duration: float = pydantic.Field(gt=0)
    profile: Literal["cycloidal", "quintic"] = "cycloidal"
    tracking: Literal["pd", "computed-torque", "prescribed"] = "pd"


@register("joint-trajectory", JointTrajectoryParams,
          "a cycloidal/quintic joint profile, PD-tracked or prescribed")
def run_joint_trajectory(model, initial, params: JointTrajectoryParams, ctx: RunContext):
    """Run ``joint-trajectory`` (see module docstring)."""
    q_final = as_vector(params.q_final, model.n, "strategy.q_final")
    profile = PointToPoint(np.array(initial.q), q_final, params.duration, params.profile)
    duration = ctx.duration or params.duration
    common = dict(duration=duration, integrator=ctx.integrator, output_dt=ctx.output_dt,
                  breakpoints=[params.duration])
    if params.tracking == "prescribed":
        result = simulate(model, initial, prescribed=profile,
                          settings={"control": {"law": "prescribed"}}, **common)
    else:

        def reference(t):
            q, qd, _ = profile(t)
            return q, qd

        law = replace(ctx, tracking=params.tracking)
        controller = law.controller(model, reference, profile, reactionless=False)
        result = simulate(model, initial, controller=controller,
                          settings={"control": law.describe_control(model)}, **common)
    q_ref = np.array([profile(t)[0] for t in result.t])
    return result.with_(series={**result.series, Q_REF: q_ref})
