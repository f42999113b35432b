"""The strategy registry.

Every ``strategy.kind`` of a scenario file maps to a parameter schema (pydantic) and a
function that plans and simulates one run.

A strategy function has the signature ``run(model, initial, params, ctx) -> SimulationResult``
where ``params`` is an instance of its schema and ``ctx`` a :class:`RunContext`.
"""

from __future__ import annotations

import numbers
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import pydantic

from reactionless.control import (
    COMPUTED_TORQUE,
    DEFAULT_BASE_RATE_GAIN,
    DEFAULT_CT_KD,
    DEFAULT_CT_KP,
    DEFAULT_KD,
    DEFAULT_KP,
    PD,
    TRACKING_LAWS,
    ComputedTorqueController,
    Gain,
    PDController,
    as_gain,
    describe_gain,
    gain_size_error,
    saturation_summary,
    torque_limits,
)
from reactionless.errors import ScenarioError, did_you_mean
from reactionless.model import model_default_gains
from reactionless.model.robot import FloatingBaseModel, State
from reactionless.planning.common import check_within_limits
from reactionless.simulation import (
    DEFAULT_MAX_SAMPLES,
    DEFAULT_OUTPUT_DT,
    IntegratorSettings,
    SimulationResult,
)

#: Knot spacing of computed-torque references, s (see :attr:`RunContext.knot_dt`).
CT_KNOT_DT = 0.2


class StrategyParams(pydantic.BaseModel):
    """Base schema of a strategy's parameters (unknown keys are errors)."""

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True)

    def planned_duration(self) -> float | None:
        """The time the strategy plans to run, s, before any ``simulation.duration``.

        Its ``duration`` (plus ``settle_time``) by default; None when it is known only
        after planning. A run cut shorter is reported ``truncated``.
        """
        duration = getattr(self, "duration", None)
        if duration is None:
            return None
        return float(duration) + float(getattr(self, "settle_time", 0.0))


@dataclass(frozen=True)
class RunContext:
    """Settings shared by every strategy.

    Attributes
    ----------
    kp, kd : float or ndarray (n,)
        PD gains of eq. (14), N m/rad and N m s/rad: one number for every joint or one per
        joint (a sequence becomes a read-only array; :func:`run_strategy` checks its size).
        The defaults are the paper's 49 / 14; :meth:`for_model` gives a model's own (the
        per-joint gains of ``satellite-7dof``), as :func:`run_strategy` does without a
        context.
    tracking : {"computed-torque", "pd"}
        The tracking law of every reference-based strategy
        (:class:`~reactionless.control.ComputedTorqueController`, or PD (14) with ``kp``,
        ``kd``).
    max_torque : float, ndarray (n,) or None
        Joint torque limits, N m, for both laws; None: the URDF's effort limits, if any.
    ct_kp, ct_kd, k_w : float
        Computed torque's acceleration gains (1/s^2, 1/s) and base-rate decay (1/s).
    duration : float or None
        Simulated time limit, s (None: the strategy's own).
    output_dt : float
        Sampling interval of the recorded series, s.
    max_samples : int
        Most samples one tracked reference records: a reference whose duration (known
        only once planned, as a capture's) would take more at ``output_dt`` is sampled
        every ``duration / max_samples`` s instead (:meth:`sample_interval`); the run's
        ``settings["output_dt_s"]`` is the interval used.
    integrator : IntegratorSettings
    progress : callable or None
        ``progress(done_fraction, message)`` for long runs.
    log : callable or None
        ``log(message)`` for the planner's decisions (``--verbose``).
    """

    kp: Gain = DEFAULT_KP
    kd: Gain = DEFAULT_KD
    tracking: str = COMPUTED_TORQUE
    max_torque: float | tuple | None = None
    ct_kp: float = DEFAULT_CT_KP
    ct_kd: float = DEFAULT_CT_KD
    k_w: float = DEFAULT_BASE_RATE_GAIN
    duration: float | None = None
    output_dt: float = DEFAULT_OUTPUT_DT
    max_samples: int = DEFAULT_MAX_SAMPLES
    integrator: IntegratorSettings = field(default_factory=IntegratorSettings)
    progress: Callable[[float, str], None] | None = None
    log: Callable[[str], None] | None = None

    def __post_init__(self):
        try:
            object.__setattr__(self, "kp", as_gain(self.kp, "kp"))
            object.__setattr__(self, "kd", as_gain(self.kd, "kd"))
        except ValueError as exc:
            raise ScenarioError(str(exc)) from None
        if self.tracking not in TRACKING_LAWS:
            raise ScenarioError(f"control.tracking: unknown law '{self.tracking}'; known: "
                                f"{', '.join(TRACKING_LAWS)}")
        if isinstance(self.max_samples, bool) or not (
                isinstance(self.max_samples, numbers.Integral) and self.max_samples >= 2):
            raise ScenarioError(f"simulation.max_samples: must be an integer of at least 2, "
                                f"got {self.max_samples!r}")
        if self.max_torque is not None and not isinstance(self.max_torque, float | int):
            object.__setattr__(self, "max_torque", tuple(float(x) for x in self.max_torque))

    @classmethod
    def for_model(cls, model: FloatingBaseModel, **settings) -> RunContext:
        """A context with ``model``'s default gains unless ``settings`` gives them.

        The gains are :func:`reactionless.model.model_default_gains`; ``settings`` are any
        other fields of the context.
        """
        kp, kd = model_default_gains(model)
        return cls(**{"kp": kp, "kd": kd, **settings})

    def report(self, fraction: float, message: str = "") -> None:
        """Forward progress, if anyone listens."""
        if self.progress is not None:
            self.progress(min(max(fraction, 0.0), 1.0), message)

    def within(self, lo: float, hi: float) -> RunContext:
        """The context with its progress reports mapped from [0, 1] onto [lo, hi].

        For a part of a run (a stage's tracking) that reports its own share done.
        """
        if self.progress is None:
            return self
        outer = self.progress

        def progress(fraction: float, message: str = "") -> None:
            outer(lo + (hi - lo) * min(max(fraction, 0.0), 1.0), message)

        return replace(self, progress=progress)

    def say(self, message: str) -> None:
        """Forward a planner decision, if anyone listens."""
        if self.log is not None:
            self.log(message)

    def torque_limits(self, model: FloatingBaseModel):
        """The run's joint torque limits (n,) N m, or None.

        :func:`~reactionless.control.torque_limits` of ``max_torque``.
        """
        return torque_limits(model, self.max_torque)

    def sample_interval(self, duration: float) -> float:
        """The sampling interval (s) of a tracked span of ``duration`` s.

        :attr:`output_dt`, or ``duration / max_samples`` where that is longer: a plan of
        hours (a far target's loop gait) sampled every 0.01 s would record millions of
        samples (gigabytes of memory and CSV).
        """
        return max(self.output_dt, float(duration) / self.max_samples)

    @property
    def knot_dt(self) -> float:
        """Knot spacing (s) of the references this context tracks.

        PD (14) sees the reference's rates only: its knots are the output samples. Computed
        torque feeds the reference's accelerations forward, whose third derivative jumps at
        every knot, and the integrator has to resolve each jump: its references have knots
        :data:`CT_KNOT_DT` apart (or the output interval, if longer). The knots are exact
        points of the plan's DOP853 integral either way.
        """
        return self.output_dt if self.tracking == PD else max(self.output_dt, CT_KNOT_DT)

    def controller(self, model: FloatingBaseModel, joint, joint_state, *,
                   reactionless: bool = True):
        """The tracking controller of a reference, with the run's law, gains and limits.

        ``joint``: ``t -> (q_r, qd_r)`` (PD); ``joint_state``: ``t -> (q_r, qd_r, qdd_r)``
        (computed torque), rad, rad/s, rad/s^2. ``reactionless``: whether the reference is
        (computed torque then keeps the base still).
        """
        limits = self.torque_limits(model)
        if self.tracking == PD:
            return PDController(joint, self.kp, self.kd, max_torque=limits)
        return ComputedTorqueController(model, joint_state, self.ct_kp, self.ct_kd, self.k_w,
                                        max_torque=limits, reactionless=reactionless)

    def describe_control(self, model: FloatingBaseModel | None = None) -> dict:
        """The tracking law, its gains and the torque limits, as plain data."""
        if self.tracking == PD:
            out = {"law": PD, "kp": describe_gain(self.kp), "kd": describe_gain(self.kd)}
        else:
            out = {"law": COMPUTED_TORQUE, "kp_1_s2": self.ct_kp, "kd_1_s": self.ct_kd,
                   "k_w_1_s": self.k_w}
        limits = None if model is None else self.torque_limits(model)
        if limits is not None:
            out["max_torque_nm"] = limits.tolist()
        return out

    def describe(self, model: FloatingBaseModel | None = None) -> dict:
        """Provenance of the shared settings (``control``: :meth:`describe_control`)."""
        return {"control": self.describe_control(model),
                "integrator": self.integrator.describe(), "output_dt_s": self.output_dt,
                "max_samples": self.max_samples}


RunFunction = Callable[[FloatingBaseModel, State, StrategyParams, RunContext], SimulationResult]


@dataclass(frozen=True)
class Strategy:
    """A registered strategy: its kind, parameter schema, runner and one-line summary."""

    kind: str
    params: type[StrategyParams]
    run: RunFunction
    summary: str


STRATEGIES: dict[str, Strategy] = {}


def register(kind: str, params: type[StrategyParams], summary: str):
    """Decorator registering a strategy function under ``kind``."""

    def deco(fn: RunFunction) -> RunFunction:
        STRATEGIES[kind] = Strategy(kind, params, fn, summary)
        return fn

    return deco


def parse_params(kind: str, raw: dict, *, where: str = "strategy") -> StrategyParams:
    """Validate a strategy table into its schema.

    Raises
    ------
    ScenarioError
        Unknown kind, unknown key, missing key or a value of the wrong type; the message
        names the field.
    """
    if kind not in STRATEGIES:
        raise ScenarioError(f"{where}.kind: unknown strategy '{kind}'"
                            f"{did_you_mean(kind, STRATEGIES)}; "
                            f"known: {', '.join(sorted(STRATEGIES))}")
    try:
        return STRATEGIES[kind].params.model_validate(raw)
    except pydantic.ValidationError as exc:
        err = exc.errors()[0]
        loc = ".".join(str(p) for p in err["loc"] if p != "")
        message = err["msg"].removeprefix("Value error, ")  # a check of the schema's own
        if err["type"] == "extra_forbidden":
            known = list(STRATEGIES[kind].params.model_fields)
            message = (f"unknown key{did_you_mean(err['loc'][-1], known)} "
                       f"(allowed: {', '.join(known)})")
        raise ScenarioError(f"{where}{'.' + loc if loc else ''}: {message}") from None


def run_strategy(model: FloatingBaseModel, initial: State, kind: str,
                 params: StrategyParams | dict, ctx: RunContext | None = None
                 ) -> SimulationResult:
    """Plan and simulate one run with the strategy ``kind``.

    Parameters
    ----------
    model : FloatingBaseModel
    initial : State
        Start state (the paper starts at rest).
    kind : str
        A key of :data:`STRATEGIES`.
    params : StrategyParams or dict
        The strategy's parameters (validated if a dict).
    ctx : RunContext, optional
        Gains, integrator, sampling, progress and log hooks (default:
        :meth:`RunContext.for_model`, the model's default gains).

    Raises
    ------
    ScenarioError
        For bad parameters or gains, or a start outside the model's joint limits (on a
        limit is fine).
    """
    if isinstance(params, dict):
        params = parse_params(kind, params)
    elif kind not in STRATEGIES:
        raise ScenarioError(f"unknown strategy '{kind}'")
    ctx = ctx or RunContext.for_model(model)
    for name in ("kp", "kd"):
        problem = gain_size_error(getattr(ctx, name), model.n)
        if problem is not None:
            raise ScenarioError(f"control.{name}: {problem}")
    check_within_limits(model, initial.q, "initial.q")
    limits = ctx.torque_limits(model)
    start = time.perf_counter()
    result = STRATEGIES[kind].run(model, initial, params, ctx)
    settings = dict(result.settings)
    settings.setdefault("strategy", {"kind": kind, **params.model_dump()})
    for key, value in ctx.describe(model).items():
        settings.setdefault(key, value)
    info = {**result.info, "wall_time_s": time.perf_counter() - start}
    message = result.message
    planned = params.planned_duration()
    if planned is None and "plan_duration_s" in info:
        planned = float(info["plan_duration_s"]) + float(getattr(params, "settle_time", 0.0))
    info["truncated"] = bool(ctx.duration is not None and planned is not None
                             and ctx.duration < planned and len(result.t)
                             and result.t[-1] >= ctx.duration - 1e-9)
    if info["truncated"]:
        message += (f"; truncated: simulation.duration {ctx.duration:g} s is shorter than "
                    f"the strategy's {planned:g} s")
    if settings["control"].get("law") != "prescribed":
        saturation = saturation_summary(result.t, result.tau, limits)
        info.update(saturation)
        if saturation["torque_saturated"]:
            message += (f"; joint torques saturated for {saturation['saturated_time_s']:.3g} s "
                        f"({saturation['saturated_samples']} samples)")
    return result.with_(info=info, settings=settings, message=message)
