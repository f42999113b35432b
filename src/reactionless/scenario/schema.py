"""The scenario file format: one pydantic schema per TOML section.

A scenario file has five tables::

    [model]       builtin = NAME, or urdf = PATH (+ kind, base_link, end_effector);
                  joint_limits, joint_rate_limits (optional, override the URDF's)
    [initial]     q (required), qd, base_position, base_yaw | base_quaternion,
                  base_linear_velocity, base_angular_velocity
    [strategy]    kind = NAME and that strategy's own parameters
    [control]     tracking ("computed-torque" | "pd"), kp, kd (PD gains: a number or
                  one per joint; defaults: the built-in model's own, else 49 and 14,
                  eq. 14), max_torque (N m, a number or one per joint; optional)
    [simulation]  duration, output_dt, integrator, rtol, atol, step, max_step (optional)

Values are checked strictly (a number must be a TOML number, not a string or a boolean)
and unknown keys are errors. The ``[strategy]`` table is validated by the registered
strategy's own schema (:func:`reactionless.planning.parse_params`), so this module knows
nothing about any particular strategy. Sizes that depend on the robot (``initial.q`` has
``n`` entries) are checked once the model is loaded, in :mod:`reactionless.scenario.scenario`.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

import numpy as np
import pydantic
from pydantic_core import PydanticCustomError

from reactionless.errors import ScenarioError, did_you_mean
from reactionless.simulation import (
    DEFAULT_ATOL,
    DEFAULT_INTEGRATOR,
    DEFAULT_MAX_SAMPLES,
    DEFAULT_OUTPUT_DT,
    DEFAULT_RTOL,
    INTEGRATORS,
)
from reactionless.simulation.integrators import DEFAULT_RK4_STEP

#: Fields where an infinite value is meaningful (an unbounded adaptive step; also every
#: entry of ``model.joint_limits`` and ``model.joint_rate_limits``, an open bound).
INFINITY_ALLOWED = {("simulation", "max_step")}

Positive = Annotated[float, pydantic.Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, pydantic.Field(ge=0, allow_inf_nan=False)]
Finite = Annotated[float, pydantic.Field(allow_inf_nan=False)]

#: Largest magnitude of a start-state entry (rad, rad/s, m, m/s): a start of 1e300 is not a
#: state, and its arithmetic overflows.
MAX_STATE_MAGNITUDE = 1e6

#: A start-state entry: finite and at most :data:`MAX_STATE_MAGNITUDE` in magnitude.
StateValue = Annotated[float, pydantic.Field(allow_inf_nan=False, ge=-MAX_STATE_MAGNITUDE,
                                             le=MAX_STATE_MAGNITUDE)]


class Section(pydantic.BaseModel):
    """A table of the scenario file: strict types, no unknown keys, immutable."""

    model_config = pydantic.ConfigDict(extra="forbid", strict=True, frozen=True)


class ModelSection(Section):
    """``[model]``: a built-in robot or a URDF file.

    Attributes
    ----------
    builtin : str, optional
        A name of :data:`reactionless.model.BUILTIN_MODELS`; exclusive with ``urdf``.
    urdf : str, optional
        URDF file path; a relative path is taken from the scenario file's folder.
    kind : {"spatial", "planar"}, optional
        Base mobility of a URDF model (default ``"spatial"``).
    base_link : str, optional
        The satellite link of a URDF model (default: the URDF root).
    end_effector : str, optional
        End-effector link or frame of a URDF model (default: the last link of the longest
        chain).
    joint_limits : list of [lower, upper], optional
        Joint position limits, rad, one pair per joint (``-inf`` / ``inf`` for an open
        side), replacing the URDF's; checked against the model (``lower < upper``).
    joint_rate_limits : list of float, optional
        Joint rate limits (n,) rad/s (> 0, ``inf`` for none), replacing the URDF's.
    allow_massless : bool, optional
        A URDF model's moving links may lack ``<inertial>`` (default: an error).
    made_by : str, optional
        The command that writes a generated URDF (named in the error when it is missing).
    fixed_joints : list of str or table of str to float, optional
        URDF joints frozen before the model is built (a gripper's fingers, mimic joints):
        names, frozen at 0, or ``{name = position}`` (rad, m for a prismatic joint). The
        model's joints, and ``[initial] q``, are the others.
    """

    builtin: str | None = None
    urdf: str | None = None
    kind: Literal["planar", "spatial"] | None = None
    base_link: str | None = None
    end_effector: str | None = None
    joint_limits: list[list[float]] | None = None
    joint_rate_limits: list[float] | None = None
    allow_massless: bool | None = None
    made_by: str | None = None
    fixed_joints: FixedJointsField = None


class InitialSection(Section):
    """``[initial]``: the start state (the base defaults to rest at the origin).

    Attributes
    ----------
    q : list of float (n,)
        Joint coordinates, rad.
    qd : list of float (n,), optional
        Joint rates, rad/s (default zero).
    base_position : list of float (3,), optional
        ``W_p_B``, m (default origin).
    base_yaw : float, optional
        Base yaw about the inertial z axis, rad; exclusive with ``base_quaternion``.
    base_quaternion : list of float (4,), optional
        ``W_quat_B``, scalar last ``(qx, qy, qz, qw)``.
    base_linear_velocity, base_angular_velocity : list of float (3,), optional
        Mixed base twist in the inertial frame, m/s and rad/s (default zero).

    Every entry is finite and at most :data:`MAX_STATE_MAGNITUDE` in magnitude.
    """

    q: list[StateValue]
    qd: list[StateValue] | None = None
    base_position: list[StateValue] | None = None
    base_yaw: StateValue | None = None
    base_quaternion: list[StateValue] | None = None
    base_linear_velocity: list[StateValue] | None = None
    base_angular_velocity: list[StateValue] | None = None


def _gain(value):
    """Check a PD gain: one positive number, or a list of positive numbers (one per joint).

    The list's size is checked against the model later. Integers become floats, so the
    resolved scenario writes ``49.0`` for ``49``.
    """
    if value is None:
        return None

    def number(x) -> bool:
        return isinstance(x, int | float) and not isinstance(x, bool)

    if number(value):
        if not value > 0:
            raise PydanticCustomError("gain", "input should be greater than 0")
        return float(value)
    if not isinstance(value, list):
        raise PydanticCustomError(
            "gain", "input should be a valid number or a list of numbers (one per joint)"
        )
    if not value:
        raise PydanticCustomError("gain", "expected a number or a list of numbers, got []")
    for k, x in enumerate(value):
        if not number(x):
            raise PydanticCustomError(
                "gain", "entry [{k}] should be a valid number, got {x}", {"k": k, "x": repr(x)}
            )
        if not x > 0:
            raise PydanticCustomError(
                "gain", "entry [{k}] should be greater than 0, got {x}", {"k": k, "x": x}
            )
    return [float(x) for x in value]


#: A PD gain in a scenario file: one number for every joint, or a list of n numbers.
GainField = Annotated[float | list[float] | None, pydantic.BeforeValidator(_gain)]


def _fixed_joints(value):
    """Check ``[model] fixed_joints``: joint names, or a table of names to finite positions."""
    if value is None:
        return None
    if isinstance(value, list) and all(isinstance(name, str) for name in value):
        return value
    if isinstance(value, dict):
        for name, x in value.items():
            if not (isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)):
                raise PydanticCustomError(
                    "fixed_joints", "{name}: the position should be a finite number (rad, m "
                    "for a prismatic joint), got {x}", {"name": name, "x": repr(x)})
        return {name: float(x) for name, x in value.items()}
    raise PydanticCustomError(
        "fixed_joints", "input should be a list of joint names or a table of joint name = "
        "position")


#: ``[model] fixed_joints``: a list of joint names (frozen at 0) or a table name -> position.
FixedJointsField = Annotated[list[str] | dict[str, float] | None,
                             pydantic.BeforeValidator(_fixed_joints)]


class ControlSection(Section):
    """``[control]``: the tracking law, PD gains of eq. (14), torque limits.

    Each gain is one positive number for every joint or a list of ``n`` positive numbers,
    one per joint (the size is checked once the model is loaded). A gain left out takes the
    model's default: :func:`reactionless.model.default_gains` for a built-in model (49 and
    14 for the paper robot, ``49 I_i`` and ``14 I_i`` per joint for ``satellite-7dof``),
    49 and 14 for a URDF model.

    Attributes
    ----------
    kp : float or list of float (n,), optional
        Proportional gain, N m/rad.
    kd : float or list of float (n,), optional
        Derivative gain, N m s/rad.
    tracking : {"computed-torque", "pd"}
        The tracking law of the reference-based strategies: computed torque that keeps the
        base still (default; acceleration gains 49 1/s^2 and 14 1/s on every joint, see
        :mod:`reactionless.control.computed_torque`) or the paper's PD (14) with ``kp``,
        ``kd``.
    max_torque : float or list of float (n,), optional
        Joint torque limits, N m, for both laws; absent: the URDF's effort limits.
    """

    kp: GainField = None
    kd: GainField = None
    tracking: Literal["computed-torque", "pd"] = "computed-torque"
    max_torque: GainField = None


class SimulationSection(Section):
    """``[simulation]``: time span, sampling and integrator.

    Attributes
    ----------
    duration : float, optional
        Simulated time, s; absent means the strategy's own duration.
    output_dt : float
        Sampling interval of ``trajectory.csv``, s.
    max_samples : int
        Most samples a run records: a run whose duration is set beforehand (here or by the
        strategy) and would record more at ``output_dt`` is refused before it starts; a
        plan whose duration comes out longer (``capture``'s) is sampled every
        ``duration / max_samples`` s instead.
    integrator : {"dop853", "rk45", "rk4"}
    rtol, atol : float
        Tolerances of the adaptive integrators (``rtol`` at least 1e-13, about 500 times
        the float64 round-off).
    step : float
        Step of ``rk4``, s.
    max_step : float
        Largest adaptive step, s (``inf``: unbounded).
    """

    duration: Positive | None = None
    output_dt: Positive = DEFAULT_OUTPUT_DT
    max_samples: Annotated[int, pydantic.Field(ge=2, strict=True)] = DEFAULT_MAX_SAMPLES
    integrator: Literal[INTEGRATORS] = DEFAULT_INTEGRATOR  # type: ignore[valid-type]
    rtol: Annotated[float, pydantic.Field(ge=1e-13, allow_inf_nan=False)] = DEFAULT_RTOL
    atol: Positive = DEFAULT_ATOL
    step: Positive = DEFAULT_RK4_STEP
    max_step: Annotated[float, pydantic.Field(gt=0)] = math.inf


class ScenarioFile(Section):
    """The whole file; ``strategy`` stays a raw table until its kind is known."""

    model: ModelSection
    initial: InitialSection
    strategy: dict[str, Any]
    control: ControlSection = ControlSection()
    simulation: SimulationSection = SimulationSection()


# ---------------------------------------------------------------------- helpers
def field_path(loc) -> str:
    """Format a location: ``("initial", "q", 1)`` -> ``"initial.q[1]"``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


def normalize(value, loc: tuple = ()):
    """Plain Python copy of ``value`` (tuples and arrays become lists); rejects NaN and inf.

    Parameters
    ----------
    value : object
        A scenario table or value, as read from TOML or given to ``Scenario.from_dict``.
    loc : tuple
        Location of ``value`` in the file, for error messages.

    Raises
    ------
    ScenarioError
        On a NaN anywhere, or an infinity outside :data:`INFINITY_ALLOWED`; the message
        names the field (without the file, which the caller prepends).
    """
    if isinstance(value, dict):
        return {key: normalize(item, (*loc, key)) for key, item in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [normalize(item, (*loc, k)) for k, item in enumerate(value)]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        limit = loc[:2] in (("model", "joint_limits"), ("model", "joint_rate_limits"))
        if math.isnan(value) or not (loc in INFINITY_ALLOWED or limit):
            raise ScenarioError(
                f"{field_path(loc)}: {value} is not allowed (numbers must be finite)"
            )
    return value


def describe_validation_error(exc: pydantic.ValidationError, schema: type[pydantic.BaseModel],
                              prefix: tuple = ()) -> str:
    """One line naming the field of the first error in ``exc`` and what is wrong with it."""
    err = exc.errors()[0]
    loc = (*prefix, *err["loc"])
    where = field_path(loc) or "scenario"
    kind = err["type"]
    if kind == "missing":
        what = f"missing section [{loc[-1]}]" if len(loc) == 1 else "missing required key"
    elif kind == "extra_forbidden":
        allowed = _allowed_keys(schema, tuple(err["loc"][:-1]))
        what = "unknown key" + (did_you_mean(loc[-1], allowed) if allowed else "")
        what += f" (allowed: {', '.join(allowed)})" if allowed else ""
    else:
        what = err["msg"][:1].lower() + err["msg"][1:]
        value = err.get("input")
        if isinstance(value, str | int | float | bool):
            what += f", got {value!r}"
    return f"{where}: {what}"


def _allowed_keys(schema: type[pydantic.BaseModel], loc: tuple) -> list[str] | None:
    cls = schema
    for part in loc:
        field = cls.model_fields.get(part) if isinstance(part, str) else None
        annotation = field.annotation if field is not None else None
        if not (isinstance(annotation, type) and issubclass(annotation, pydantic.BaseModel)):
            return None
        cls = annotation
    return list(cls.model_fields)
