"""A scenario: one robot, one start state, one strategy and the simulation settings.

A scenario is read from a TOML file (see :mod:`reactionless.scenario.schema` for the
format), checked completely before anything runs -- the model is built, every size is
checked against it, the strategy table is validated by its registered schema -- and then
run with :meth:`Scenario.run`. :meth:`Scenario.resolved` gives the same scenario with
every default written out; that is what ``scenario.resolved.toml`` holds, so any run can
be repeated exactly.
"""

from __future__ import annotations

import copy
import enum
import hashlib
import tomllib
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pydantic
import tomli_w

from reactionless.control import DEFAULT_KD, DEFAULT_KP
from reactionless.errors import ModelError, ReactionlessError, ScenarioError
from reactionless.model import (
    BUILTIN_MODELS,
    SPATIAL,
    FloatingBaseModel,
    State,
    builtin_model,
    default_gains,
)
from reactionless.planning import STRATEGIES, RunContext, StrategyParams, parse_params, run_strategy
from reactionless.planning.common import check_within_limits
from reactionless.scenario.budget import check_budget
from reactionless.scenario.schema import (
    ControlSection,
    InitialSection,
    ModelSection,
    ScenarioFile,
    SimulationSection,
    describe_validation_error,
    normalize,
)
from reactionless.simulation import IntegratorSettings, SimulationResult

#: Sizes of the base-state vectors of ``[initial]``.
_BASE_SIZES = {"base_position": 3, "base_quaternion": 4, "base_linear_velocity": 3,
               "base_angular_velocity": 3}


def read_toml(path: str | Path, what: str) -> dict:
    """The TOML file at ``path`` as nested dicts; ``what`` names it in errors ("scenario").

    Raises
    ------
    ScenarioError
        If the file is missing, a directory, unreadable, not UTF-8 or not TOML; one line
        naming the file.
    """
    source, path = str(path), Path(path)
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ScenarioError(f"{source}: {what} file not found") from None
    except IsADirectoryError:
        raise ScenarioError(f"{source}: is a directory, not a {what} file") from None
    except OSError as exc:
        raise ScenarioError(f"{source}: cannot read ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise ScenarioError(f"{source}: not UTF-8 text") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML ({exc})") from None


@dataclass(frozen=True, eq=False)
class Scenario:
    """A validated scenario, ready to run.

    Build one with :meth:`from_toml` or :meth:`from_dict`; every check happens there, so
    a :class:`Scenario` that exists can run.

    Attributes
    ----------
    source : str
        Where it came from (the file path as given), used in messages.
    model : FloatingBaseModel
        The robot.
    initial : State
        Start state (mixed base velocity, inertial frame).
    kind : str
        Strategy name, a key of :data:`reactionless.planning.STRATEGIES`.
    params : StrategyParams
        The strategy's validated parameters.
    control : ControlSection
        PD gains, resolved: every gain is set (the model's default where the file has none).
    simulation : SimulationSection
        Duration, sampling, integrator.
    urdf_text : str or None
        A URDF model's file as read (None for a built-in model); ``write_run`` copies it
        into the run folder as ``model.urdf``.
    """

    source: str
    model: FloatingBaseModel
    initial: State
    kind: str
    params: StrategyParams
    control: ControlSection
    simulation: SimulationSection
    _resolved: dict = field(repr=False)
    urdf_text: str | None = field(default=None, repr=False)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_toml(cls, path: str | Path) -> Scenario:
        """Read and validate a scenario file.

        Parameters
        ----------
        path : str or Path
            The TOML file. A relative ``model.urdf`` is resolved against its folder.

        Raises
        ------
        ScenarioError
            If the file cannot be read, is not TOML, or any field is wrong; the one-line
            message names the file and the field.
        """
        source = str(path)
        path = Path(path)
        return cls.from_dict(read_toml(path, "scenario"), source=source, base_dir=path.parent)

    @classmethod
    def from_dict(cls, data: dict, *, source: str = "scenario",
                  base_dir: str | Path | None = None) -> Scenario:
        """Validate a scenario given as nested dicts (the TOML structure).

        Parameters
        ----------
        data : dict
            Tables ``model``, ``initial``, ``strategy`` and optionally ``control`` and
            ``simulation``. Sequences may be lists, tuples or arrays.
        source : str
            Name used at the start of error messages.
        base_dir : str or Path, optional
            Folder a relative ``model.urdf`` is taken from (default: the working folder).

        Raises
        ------
        ScenarioError
            On any problem, with a one-line message ``"<source>: <field>: <what>"``.
        """
        if not isinstance(data, dict):
            raise ScenarioError(f"{source}: a scenario is a table, not {type(data).__name__}")
        try:
            data = normalize(data)
        except ScenarioError as exc:
            raise ScenarioError(f"{source}: {exc}") from None
        try:
            parsed = ScenarioFile.model_validate(data)
        except pydantic.ValidationError as exc:
            message = describe_validation_error(exc, ScenarioFile)
            raise ScenarioError(f"{source}: {message}") from None

        kind, params = _strategy(parsed.strategy, source)
        model, model_table = _load_model(parsed.model, source, Path(base_dir or "."))
        initial, initial_table = _initial_state(model, parsed.initial, source)
        strategy_table = {"kind": kind, **_toml_ready(params.model_dump())}
        try:
            same = parse_params(kind, _without_kind(strategy_table)) == params
        except ScenarioError:
            same = False
        if not same:  # a strategy schema whose values do not survive TOML
            raise ScenarioError(
                f"{source}: strategy: the parameters of '{kind}' cannot be written back exactly"
            )
        try:
            _integrator(parsed.simulation)
        except ValueError as exc:
            raise ScenarioError(f"{source}: simulation: {exc}") from None
        control = _control(parsed.control, parsed.model, model, source)
        _check_budget(model, initial, params, control, parsed.simulation, source)
        simulation = {k: v for k, v in parsed.simulation.model_dump().items() if v is not None}
        resolved = {"model": model_table, "initial": initial_table, "strategy": strategy_table,
                    "control": {k: v for k, v in control.model_dump().items()
                                if v is not None},
                    "simulation": simulation}
        urdf_text = _read_text(model_table["urdf"]) if "urdf" in model_table else None
        return cls(source, model, initial, kind, params, control, parsed.simulation, resolved,
                   urdf_text)

    def updated(self, changes: dict) -> Scenario:
        """Return a new scenario with some fields changed, validated again.

        ``changes`` is merged into :meth:`resolved` table by table (``{"simulation":
        {"duration": 2.0}}`` changes one value); a ``strategy`` table that names a
        ``kind`` replaces the strategy table whole. With a new ``model``, an ``initial``
        table replaces the old one whole, and without a ``control`` table the gains that
        equal the old model's defaults become the new model's defaults.
        """
        data = self.resolved()
        if "model" in changes and "control" not in changes:
            # Gains that were the old model's defaults follow the new model; gains the
            # scenario set stay (and must fit the new model).
            defaults = dict(zip(("kp", "kd"), _default_gains(data["model"].get("builtin")),
                                strict=True))
            data["control"] = {k: v for k, v in data["control"].items()
                               if v != defaults.get(k)}
        whole = {"initial"} if "model" in changes else set()  # a new model's own start
        for section, table in changes.items():
            if section in whole or (
                    section == "strategy" and isinstance(table, dict) and "kind" in table):
                data[section] = dict(table)
            elif isinstance(table, dict) and isinstance(data.get(section), dict):
                data[section] = {**data[section], **table}
            else:
                data[section] = table
        return Scenario.from_dict(data, source=self.source)

    def with_strategy(self, kind: str, params: dict) -> Scenario:
        """Return the same robot, start and settings with another strategy (``params`` raw)."""
        return self.updated({"strategy": {"kind": kind, **params}})

    # ------------------------------------------------------------------ views
    def resolved(self) -> dict:
        """Return the scenario with every default filled in, as plain TOML-ready tables.

        A relative URDF path is made absolute. Writing this dict as TOML and loading it
        again gives a scenario that runs identically. ``simulation.duration`` is absent
        when the strategy's own duration applies.
        """
        return copy.deepcopy(self._resolved)

    def to_toml(self, *, urdf: str | None = None) -> str:
        """Return the text of ``scenario.resolved.toml``: :meth:`resolved` and a header.

        ``urdf``: the path written for ``model.urdf`` instead of the absolute one (a run
        folder's own copy, ``"model.urdf"``).
        """
        from reactionless import __version__

        tables = self.resolved()
        if urdf is not None and "urdf" in tables["model"]:
            tables["model"]["urdf"] = urdf

        header = (
            f"# Resolved scenario, written by reactionless {__version__} from {self.source!r}.\n"
            "# Every default is filled in: `reactionless run THIS_FILE --out DIR` repeats "
            "the run.\n\n"
        )
        return header + tomli_w.dumps(tables)

    def context(self, *, progress: Callable[[float, str], None] | None = None,
                log: Callable[[str], None] | None = None) -> RunContext:
        """Build the :class:`RunContext` of this scenario, with optional hooks."""
        return RunContext(  # a list of gains becomes a per-joint array
            kp=self.control.kp, kd=self.control.kd, tracking=self.control.tracking,
            max_torque=self.control.max_torque, duration=self.simulation.duration,
            output_dt=self.simulation.output_dt, max_samples=self.simulation.max_samples,
            integrator=_integrator(self.simulation),
            progress=progress, log=log)

    # ------------------------------------------------------------------ running
    def run(self, *, progress: Callable[[float, str], None] | None = None,
            log: Callable[[str], None] | None = None) -> SimulationResult:
        """Plan and simulate the scenario.

        Parameters
        ----------
        progress : callable, optional
            ``progress(done_fraction, message)``, called by long-running strategies.
        log : callable, optional
            ``log(message)``, receives the planner's decisions.

        Returns
        -------
        SimulationResult
            Its ``settings`` also hold the resolved scenario (``"scenario"``), where it came
            from (``"scenario_source"``) and a SHA-256 of the model's URDF
            (``"model_sha256"``).

        Raises
        ------
        ReactionlessError
            If the strategy rejects its input (for instance a ``q_final`` of the wrong
            size); the message starts with :attr:`source`.
        """
        ctx = self.context(progress=progress, log=log)
        m = self.model
        ctx.say(f"model {m.name}: {m.kind}, n = {m.n}, m = {m.m}, DOR = {m.degree_of_redundancy}")
        ctx.say(f"strategy {self.kind}: {self._resolved['strategy']}")
        sim = self._resolved["simulation"]
        ctx.say(f"simulation: duration {sim.get('duration', 'from the strategy')}, "
                f"integrator {ctx.integrator.describe()}, output every {ctx.output_dt} s")
        ctx.report(0.0, "starting")
        try:
            result = run_strategy(self.model, self.initial, self.kind, self.params, ctx)
        except ReactionlessError as exc:
            prefixed = _with_source(exc, self.source)
            if prefixed is exc:
                raise
            raise prefixed from exc
        ctx.report(1.0, result.status)
        ctx.say(f"run ended: {result.status} ({result.message})")
        return result.with_(settings={
            **result.settings, "scenario": self.resolved(), "scenario_source": self.source,
            "model_sha256": hashlib.sha256(self.model.urdf.encode()).hexdigest(),
            "model_notes": list(self.model.notes)})


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file (same as :meth:`Scenario.from_toml`)."""
    return Scenario.from_toml(path)


# ---------------------------------------------------------------------- helpers
def _strategy(table: dict, source: str) -> tuple[str, StrategyParams]:
    known = ", ".join(sorted(STRATEGIES))
    if "kind" not in table:
        raise ScenarioError(f"{source}: strategy.kind: missing required key (known: {known})")
    kind = table["kind"]
    if not isinstance(kind, str):
        raise ScenarioError(f"{source}: strategy.kind: expected a strategy name, got {kind!r}")
    return kind, parse_params(kind, _without_kind(table), where=f"{source}: strategy")


def _without_kind(table: dict) -> dict:
    return {k: v for k, v in table.items() if k != "kind"}


def _load_model(spec: ModelSection, source: str, base_dir: Path) -> tuple[FloatingBaseModel, dict]:
    """Build the model of ``[model]`` (with its joint limits) and its resolved table."""
    model, table = _load_arm(spec, source, base_dir)
    for key in ("joint_limits", "joint_rate_limits"):
        value = getattr(spec, key)
        if value is None:
            continue
        try:
            model = model.with_limits(**{key: value})
        except ModelError as exc:
            raise ScenarioError(f"{source}: model.{exc}") from None
        table[key] = value
    return model, table


def _load_arm(spec: ModelSection, source: str, base_dir: Path) -> tuple[FloatingBaseModel, dict]:
    """Build the arm of ``[model]`` and its resolved table (without the limits)."""
    if (spec.builtin is None) == (spec.urdf is None):
        names = ", ".join(sorted(BUILTIN_MODELS))
        what = "not both" if spec.builtin is not None else "one is required"
        raise ScenarioError(f"{source}: model: give builtin = NAME ({names}) or urdf = PATH, "
                            f"{what}")
    if spec.builtin is not None:
        for key in ("kind", "base_link", "end_effector", "allow_massless", "made_by",
                    "fixed_joints"):
            if getattr(spec, key) is not None:
                raise ScenarioError(
                    f"{source}: model.{key}: only for a urdf model; the built-in model "
                    f"'{spec.builtin}' fixes it"
                )
        try:
            model = builtin_model(spec.builtin)
        except ModelError as exc:
            raise ScenarioError(f"{source}: model.builtin: {exc}") from None
        return model, {"builtin": spec.builtin}

    path = Path(spec.urdf).expanduser()
    if not path.is_absolute():
        path = base_dir / path
    path = path.resolve()
    if not path.is_file():
        hint = f"; {spec.made_by} writes it" if spec.made_by else ""
        raise ScenarioError(f"{source}: model.urdf: file not found: {path}{hint}")
    kind = spec.kind or SPATIAL

    def build(end_effector):
        return FloatingBaseModel.from_urdf(path, kind=kind, base_link=spec.base_link,
                                           end_effector=end_effector,
                                           allow_massless=bool(spec.allow_massless),
                                           fixed_joints=spec.fixed_joints)

    try:
        model = build(spec.end_effector)
    except ModelError as exc:
        field = "urdf"
        links = _link_names(path) if spec.base_link is not None else None
        if links is not None and spec.base_link not in links:
            field = "base_link"
        elif spec.end_effector is not None:
            try:
                build(None)
                field = "end_effector"
            except ModelError:
                pass
        raise ScenarioError(f"{source}: model.{field}: {exc}") from None
    table = {"urdf": str(path), "kind": kind, "base_link": model.base_link,
             "end_effector": model.ee_frame}
    for key in ("allow_massless", "made_by", "fixed_joints"):  # kept where given
        if getattr(spec, key):
            table[key] = getattr(spec, key)
    return model, table


def _read_text(path: str) -> str | None:
    """The text of the file at ``path``, or None if it cannot be read."""
    try:
        return Path(path).read_text()
    except (OSError, UnicodeDecodeError):
        return None


def _link_names(path: Path) -> list[str] | None:
    """Link names of a URDF file, or None if it does not parse."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError):
        return None
    return [el.get("name") for el in root.findall("link")]


def _default_gains(builtin: str | None):
    """Default ``(kp, kd)`` of a model section: the built-in model's, or 49 / 14."""
    return default_gains(builtin) if builtin is not None else (DEFAULT_KP, DEFAULT_KD)


def _control(spec: ControlSection, model_spec: ModelSection, model: FloatingBaseModel,
             source: str) -> ControlSection:
    """``[control]`` with every gain set, each checked against the model's ``n``.

    A gain left out takes :func:`reactionless.model.default_gains` of a built-in model, or
    the paper's 49 / 14 for a URDF model.
    """
    kp0, kd0 = _default_gains(model_spec.builtin)
    gains = {"kp": spec.kp if spec.kp is not None else kp0,
             "kd": spec.kd if spec.kd is not None else kd0, "max_torque": spec.max_torque}
    for name, value in gains.items():
        if isinstance(value, list) and len(value) != model.n:
            raise ScenarioError(
                f"{source}: control.{name}: expected one number or {model.n} numbers (one per "
                f"joint of '{model.name}'), got {len(value)}"
            )
    return ControlSection.model_validate({**gains, "tracking": spec.tracking})


def _initial_state(model: FloatingBaseModel, spec: InitialSection, source: str):
    """Build the start :class:`State` of ``[initial]`` and its resolved table."""

    def sized(name: str, values: list[float] | None, size: int) -> list[float] | None:
        if values is not None and len(values) != size:
            raise ScenarioError(f"{source}: initial.{name}: expected {size} numbers, "
                                f"got {len(values)}")
        return values

    n = model.n
    q = sized("q", spec.q, n)
    qd = sized("qd", spec.qd, n)
    base = {name: sized(name, getattr(spec, name), size) for name, size in _BASE_SIZES.items()}
    if spec.base_yaw is not None and base["base_quaternion"] is not None:
        raise ScenarioError(f"{source}: initial.base_yaw: give base_yaw or base_quaternion, "
                            "not both")
    try:
        state = model.state(q, qd=qd, base_yaw=spec.base_yaw, **base)
        check_within_limits(model, state.q, "q")
    except ReactionlessError as exc:
        raise ScenarioError(f"{source}: initial: {exc}") from None
    table = {"q": q, "qd": qd if qd is not None else [0.0] * n,
             "base_position": base["base_position"] or [0.0, 0.0, 0.0]}
    if base["base_quaternion"] is not None:
        table["base_quaternion"] = base["base_quaternion"]
    else:
        table["base_yaw"] = spec.base_yaw if spec.base_yaw is not None else 0.0
    table["base_linear_velocity"] = base["base_linear_velocity"] or [0.0, 0.0, 0.0]
    table["base_angular_velocity"] = base["base_angular_velocity"] or [0.0, 0.0, 0.0]
    return state, {k: list(v) if isinstance(v, list) else v for k, v in table.items()}


def _check_budget(model: FloatingBaseModel, initial: State, params: StrategyParams,
                  control: ControlSection, sim: SimulationSection, source: str) -> None:
    """:func:`~reactionless.scenario.budget.check_budget` with the scenario's settings."""
    duration = sim.duration if sim.duration is not None else params.planned_duration()
    law = getattr(params, "tracking", None) or control.tracking
    try:
        check_budget(model, initial, duration=duration, output_dt=sim.output_dt,
                     max_samples=sim.max_samples, method=sim.integrator, step=sim.step,
                     max_step=sim.max_step, law=law, kp=control.kp, kd=control.kd)
    except ScenarioError as exc:
        raise ScenarioError(f"{source}: {exc}") from None


def _integrator(sim: SimulationSection) -> IntegratorSettings:
    return IntegratorSettings(method=sim.integrator, rtol=sim.rtol, atol=sim.atol, step=sim.step,
                              max_step=sim.max_step)


def _toml_ready(value):
    """Return a TOML-ready copy of a dumped pydantic value (None entries dropped)."""
    if isinstance(value, dict):
        return {str(k): _toml_ready(v) for k, v in value.items() if v is not None}
    if isinstance(value, list | tuple | set | frozenset):
        return [_toml_ready(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, enum.Enum):
        return value.value
    return value


def _with_source(exc: ReactionlessError, source: str) -> ReactionlessError:
    """``exc`` with its message prefixed by the scenario source (same type if possible)."""
    message = str(exc)
    if message.startswith(f"{source}:"):
        return exc
    try:
        return type(exc)(f"{source}: {message}")
    except Exception:  # an error type with a custom constructor
        return ScenarioError(f"{source}: {message}")
