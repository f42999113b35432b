"""The strategy registry.

Every ``strategy.kind`` of a scenario file maps to a parameter schema (pydantic) and a
function that plans and simulates one run.

A strategy function has the signature ``run(model, initial, params, ctx) -> SimulationResult``
where ``params`` is an instance of its schema and ``ctx`` a :class:`RunContext`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import pydantic

from reactionless.control import (
    DEFAULT_KD,
    DEFAULT_KP,
    Gain,
    as_gain,
    describe_gain,
    gain_size_error,
)
from reactionless.errors import ScenarioError
from reactionless.model import model_default_gains
from reactionless.model.robot import FloatingBaseModel, State
from reactionless.simulation import DEFAULT_OUTPUT_DT, IntegratorSettings, SimulationResult


class StrategyParams(pydantic.BaseModel):
    """Base schema of a strategy's parameters (unknown keys are errors)."""

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True)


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
    duration : float or None
        Simulated time limit, s (None: the strategy's own).
    output_dt : float
        Sampling interval of the recorded series, s.
    integrator : IntegratorSettings
    progress : callable or None
        ``progress(done_fraction, message)`` for long runs.
    log : callable or None
        ``log(message)`` for the planner's decisions (``--verbose``).
    """

    kp: Gain = DEFAULT_KP
    kd: Gain = DEFAULT_KD
    duration: float | None = None
    output_dt: float = DEFAULT_OUTPUT_DT
    integrator: IntegratorSettings = field(default_factory=IntegratorSettings)
    progress: Callable[[float, str], None] | None = None
    log: Callable[[str], None] | None = None

    def __post_init__(self):
        try:
            object.__setattr__(self, "kp", as_gain(self.kp, "kp"))
            object.__setattr__(self, "kd", as_gain(self.kd, "kd"))
        except ValueError as exc:
            raise ScenarioError(str(exc)) from None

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

    def say(self, message: str) -> None:
        """Forward a planner decision, if anyone listens."""
        if self.log is not None:
            self.log(message)

    def describe(self) -> dict:
        """Provenance of the shared settings."""
        return {"control": {"law": "pd", "kp": describe_gain(self.kp),
                            "kd": describe_gain(self.kd)},
                "integrator": self.integrator.describe(), "output_dt_s": self.output_dt}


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
        raise ScenarioError(f"{where}.kind: unknown strategy '{kind}'; "
                            f"known: {', '.join(sorted(STRATEGIES))}")
    try:
        return STRATEGIES[kind].params.model_validate(raw)
    except pydantic.ValidationError as exc:
        err = exc.errors()[0]
        loc = ".".join(str(p) for p in err["loc"])
        raise ScenarioError(f"{where}.{loc}: {err['msg']}") from None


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
    start = time.perf_counter()
    result = STRATEGIES[kind].run(model, initial, params, ctx)
    settings = dict(result.settings)
    settings.setdefault("strategy", {"kind": kind, **params.model_dump()})
    for key, value in ctx.describe().items():
        settings.setdefault(key, value)
    return result.with_(info={**result.info, "wall_time_s": time.perf_counter() - start},
                        settings=settings)
