"""Strategy ``joint-space``: reactionless joint motion from eq. (6)-(7) or the pseudo-inverse.

``method = "partition"`` (coordinate partitioning, eq. 6-7): the ``independent`` joints
(DOR = n - m of them, 1-based numbers) follow a point-to-point profile to their
``q_final`` values; the dependent joints follow
``qd^d = -H~bm^d^{-1} H~bm^i qd^i``. When ``H~bm^d`` loses rank (``|det|`` below
``singularity_threshold``) the run stops with status ``singular``; where a planned joint
rate exceeds ``max_joint_rate`` with ``rate_limit``; where a (dependent) joint reaches a
position limit with ``joint_limit``. A ``q_final`` outside the limits is refused.

``method = "pseudo-inverse"``: a desired motion of all joints (profile to ``q_final``, n
values) is projected onto the reaction null space, ``qd = (E - H~bm^+ H~bm) qd_des``, as in
[13]; the final angles are then in general not reached exactly.

Both references are tracked by PD (14). The paper notes that neither gives a direct way
to bring the end-effector to a goal; a ``target`` may be given for reporting only.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import pydantic

from reactionless.control import PointToPoint
from reactionless.dynamics.reactionless import (
    Partition,
    null_space_projector,
    partitioned_rates,
    singularity_index,
)
from reactionless.errors import ScenarioError
from reactionless.math import as_vector
from reactionless.planning.base import RunContext, StrategyParams, register
from reactionless.planning.common import (
    DEFAULT_MAX_JOINT_RATE,
    check_within_limits,
    finish,
    joint_limit_event,
    rate_limit_event,
)
from reactionless.planning.kinematics import ZeroMomentumKinematics
from reactionless.planning.targets import DEFAULT_CAPTURE_TOLERANCE, target_vector
from reactionless.planning.tracking import Plan, plan_and_track


class JointSpaceParams(StrategyParams):
    """Parameters of ``joint-space``.

    Attributes
    ----------
    method : {"partition", "pseudo-inverse"}
    q_final : list of float
        Final angles, rad: of the independent joints (partition, n - m values) or of all
        joints (pseudo-inverse, n values).
    independent : list of int or None
        1-based numbers of the independent joints (partition); default the last n - m.
    duration : float
        Profile duration, s.
    profile : {"cycloidal", "quintic"}
    singularity_threshold : float
        Stop when ``|det H~bm^d|`` falls below this (partition).
    max_joint_rate : float
        Stop (status ``rate_limit``) when a planned joint rate exceeds this, rad/s (or the
        model's joint rate limit where smaller).
    target : list of float or None
        A point to report the end-effector's distance to (no effect on the motion).
    """

    method: Literal["partition", "pseudo-inverse"] = "partition"
    q_final: list[float]
    independent: list[int] | None = None
    duration: float = pydantic.Field(20.0, gt=0)
    profile: Literal["cycloidal", "quintic"] = "cycloidal"
    singularity_threshold: float = pydantic.Field(1e-6, ge=0)
    max_joint_rate: float = pydantic.Field(DEFAULT_MAX_JOINT_RATE, gt=0)
    target: list[float] | None = None


def _partition(model, params: JointSpaceParams) -> Partition:
    n, dor = model.n, model.degree_of_redundancy
    numbers = params.independent or list(range(n - dor + 1, n + 1))
    if len(numbers) != dor or len(set(numbers)) != dor or not all(1 <= k <= n for k in numbers):
        raise ScenarioError(f"strategy.independent: expected {dor} distinct joint numbers in "
                            f"1..{n}, got {numbers}")
    ind = np.array(sorted(k - 1 for k in numbers))
    dep = np.array([j for j in range(n) if j not in set(ind)])
    return Partition(dependent=dep, independent=ind)


@register("joint-space", JointSpaceParams,
          "reactionless joint motion, eq. (6)-(7) or pseudo-inverse")
def run_joint_space(model, initial, params: JointSpaceParams, ctx: RunContext):
    """Run ``joint-space`` (see module docstring)."""
    kin = ZeroMomentumKinematics(model, initial)
    y0 = kin.initial_vector(initial)
    events = []
    if params.method == "partition":
        part = _partition(model, params)
        qf = as_vector(params.q_final, len(part.independent), "strategy.q_final")
        check_within_limits(model, qf, "strategy.q_final", part.independent)
        profile = PointToPoint(initial.q[part.independent], qf, params.duration, params.profile)

        def law(t, y, terms):
            return partitioned_rates(terms.Hbm, part, profile(t)[1])

        def singular(t, y, terms):
            return singularity_index(terms.Hbm[:, part.dependent]) - params.singularity_threshold

        if params.singularity_threshold > 0:
            events.append((singular, "singular", "H~bm^d lost rank"))
        info = {"independent_joints": [int(j) + 1 for j in part.independent]}
    else:
        qf = as_vector(params.q_final, model.n, "strategy.q_final")
        check_within_limits(model, qf, "strategy.q_final")
        profile = PointToPoint(np.array(initial.q), qf, params.duration, params.profile)

        def law(t, y, terms):
            return null_space_projector(terms.Hbm) @ profile(t)[1]

        info = {}
    events.append(rate_limit_event(law, params.max_joint_rate, model))
    limit = joint_limit_event(model, initial.q, kin.na)
    if limit is not None:
        events.append(limit)
    T = ctx.duration or params.duration
    plan = Plan(kin, y0, law, 0.0, T, tuple(events))
    result = plan_and_track(model, initial, plan, ctx, breakpoints=[params.duration])
    info["method"] = params.method
    target = None if params.target is None else target_vector(model, params.target)
    return finish(result, target=target, tolerance=DEFAULT_CAPTURE_TOLERANCE, info=info)
