"""Strategy ``hybrid``: HDC to get close, then task-space control to capture (Sec. IV).

Stage 1 runs Algorithm 1 (:mod:`reactionless.planning.hdc`) for ``hdc_duration`` seconds
(or until it captures or stalls); stage 2 plans a task-space motion (eq. 15-17) from the
end-effector's position at the switch to the target over ``task_space_duration`` seconds,
with the same singularity watch. The paper uses 10 s + 10 s.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Literal

import numpy as np
import pydantic

from reactionless.planning.base import RunContext, StrategyParams, register
from reactionless.planning.common import (
    DEFAULT_MAX_JOINT_RATE,
    NORMALISED,
    SINGULARITY_MEASURES,
    finish,
    singularity_threshold,
)
from reactionless.planning.hdc import (
    DEFAULT_PRESELECT,
    DEFAULT_PRIMITIVE_SPEED,
    DEFAULT_WINDOW,
    Screen,
    hdc_search,
    switches,
)
from reactionless.planning.redundancy import (
    DEFAULT_REDUNDANCY_GAIN,
    NONE,
    REDUNDANCY_CHOICES,
    check_redundancy,
)
from reactionless.planning.targets import DEFAULT_CAPTURE_TOLERANCE, check_reachable, target_vector
from reactionless.planning.task_space import (
    DEFAULT_POSITION_GAIN,
    DEFAULT_SINGULARITY_MEASURE,
    TaskSpaceSettings,
    task_space_plan,
    task_space_stage,
)
from reactionless.simulation import PRIMITIVE, SimulationResult


class HybridParams(StrategyParams):
    """Parameters of ``hybrid`` (see :class:`HdcParams` and :class:`TaskSpaceParams`).

    ``redundancy`` and ``redundancy_gain`` apply to the task-space stage and to the screen's
    check of it; ``singularity_measure`` and ``singularity_threshold`` (None: the measure's
    default) to the task-space stage and to the screen's cut of the HDC windows.
    """

    target: list[float]
    hdc_duration: float = pydantic.Field(10.0, gt=0)
    task_space_duration: float = pydantic.Field(10.0, gt=0)
    settle_time: float = pydantic.Field(5.0, ge=0)
    window: float = pydantic.Field(DEFAULT_WINDOW, gt=0)
    primitive_speed: float = pydantic.Field(DEFAULT_PRIMITIVE_SPEED, gt=0)
    capture_tolerance: float = pydantic.Field(DEFAULT_CAPTURE_TOLERANCE, gt=0)
    min_progress: float = pydantic.Field(1e-3, ge=0)
    preselect: int = pydantic.Field(DEFAULT_PRESELECT, ge=1)
    singularity_measure: Literal[SINGULARITY_MEASURES] = DEFAULT_SINGULARITY_MEASURE  # type: ignore[valid-type]
    singularity_threshold: float | None = pydantic.Field(None, ge=0)
    position_gain: float = pydantic.Field(DEFAULT_POSITION_GAIN, ge=0)
    max_joint_rate: float = pydantic.Field(DEFAULT_MAX_JOINT_RATE, gt=0)
    screen_singular: bool = True
    smooth_transition: bool = True
    redundancy: Literal[REDUNDANCY_CHOICES] = NONE  # type: ignore[valid-type]
    redundancy_gain: float = pydantic.Field(DEFAULT_REDUNDANCY_GAIN, ge=0)

    def planned_duration(self) -> float:
        """Both stages and the settling time, s."""
        return float(self.hdc_duration + self.task_space_duration + self.settle_time)


@register("hybrid", HybridParams, "HDC to get close, then task-space control (Sec. IV)")
def run_hybrid(model, initial, params: HybridParams, ctx: RunContext):
    """Run ``hybrid`` (see module docstring)."""
    target = target_vector(model, params.target)
    check_reachable(model, initial, target)
    check_redundancy(model, params.redundancy)
    tol = params.capture_tolerance
    threshold = singularity_threshold(params.singularity_measure, params.singularity_threshold)
    stage2_settings = TaskSpaceSettings(
        T=params.task_space_duration, settle=params.settle_time,
        threshold=threshold, gain=params.position_gain,
        max_joint_rate=params.max_joint_rate, continue_motion=params.smooth_transition,
        redundancy=params.redundancy, redundancy_gain=params.redundancy_gain,
        measure=params.singularity_measure)
    check_settings = replace(stage2_settings, settle=0.0)

    def accept(state, t):
        """Tell whether the task-space stage from ``state`` is free of singularities."""
        ref = task_space_plan(model, state, target, check_settings, t0=t, knot_dt=0.5,
                              rtol=1e-7)
        return ref.status == "completed"

    screen = (Screen(s_floor=threshold, accept=accept,
                     normalised=params.singularity_measure == NORMALISED)
              if params.screen_singular else None)
    stage1 = hdc_search(model, initial, target, t0=0.0, t_limit=params.hdc_duration,
                        window=params.window, speed=params.primitive_speed, tolerance=tol,
                        min_progress=params.min_progress, ctx=ctx, progress_span=(0.0, 0.8),
                        screen=screen, preselect=params.preselect)
    info = {"primitive_switches": switches(stage1.decisions),
            "planning_steps": len(stage1.decisions), "primitive_sequence": stage1.decisions,
            "primitive_speed_rad_s": params.primitive_speed, "window_s": params.window,
            "hdc_stage_status": stage1.status,
            "singularity_measure": params.singularity_measure,
            "singularity_threshold": threshold}
    parts: list[SimulationResult] = []
    state, t_switch = initial, 0.0
    if stage1.result is not None:
        parts.append(stage1.result)
        state, t_switch = stage1.result.final_state, float(stage1.result.t[-1])
    info["stage_switch_time_s"] = t_switch
    if stage1.status == "captured" and stage1.result is not None:
        result = stage1.result.with_(
            status="captured", message=f"captured at t = {t_switch:.3f} s in the HDC stage")
        info["stage_switch_time_s"] = None  # no task-space stage ran
    else:
        ctx.say(f"t = {t_switch:.2f} s: switching to task-space control ({stage1.status})")
        stage2, info2 = task_space_stage(model, state, target, stage2_settings, t0=t_switch,
                                         tolerance=tol, ctx=ctx.within(0.8, 1.0))
        info.update(info2)
        stage2 = stage2.with_(series={**stage2.series, PRIMITIVE: np.zeros(len(stage2.t))})
        parts.append(stage2)
        result = SimulationResult.concatenate(parts) if len(parts) > 1 else stage2
    ctx.report(1.0, "hybrid done")
    return finish(result, target=target, tolerance=tol, info=info)
