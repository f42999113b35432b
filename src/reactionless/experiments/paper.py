"""The paper's three experiments and the GJM baseline, from one call.

:func:`run_paper` runs, on the built-in paper robot from the paper's start
(``q = [-1.3, 2.9, 2.6]`` rad) to its target (``[2.8, -0.5]`` m) with ``Kp = 49``,
``Kd = 14``: HDC (window 5 s), task-space control (``T = 30`` s), the hybrid (10 s + 10 s)
and the conventional GJM-based resolved motion rate control; it writes each run like
``reactionless run`` does, the paper's figures, a ``metrics.json`` with one entry per
strategy and a ``claims`` entry that checks the paper's four claims (NOTES.md) against the
measured numbers, and a ``summary.md`` table.

The same comparison runs on another built-in model (``run_paper(..., model=
"satellite-7dof")``) with that model's start, target and settings from
:data:`PAPER_SETUPS`; the claims keep the paper's texts and check them with that model's
numbers.

Parameters the paper leaves out are ours and are listed in :data:`OUR_PARAMETERS` (and in
every run's resolved scenario).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from reactionless.errors import ScenarioError
from reactionless.experiments.parallel import run_scenarios_with_figures, worker_count
from reactionless.math import jsonable
from reactionless.scenario import Scenario, atomic_directory
from reactionless.simulation import SimulationResult, provenance

PAPER_START = [-1.3, 2.9, 2.6]  # rad
PAPER_TARGET = [2.8, -0.5]  # m
PAPER_WINDOW = 5.0  # s, Algorithm 1's dt
PAPER_TASK_SPACE_T = 30.0  # s
PAPER_HYBRID = (10.0, 10.0)  # s, HDC stage then task-space stage

#: Values the paper does not give, chosen here (see README, "Reproducing the paper").
OUR_PARAMETERS = {
    "primitive_speed": 0.4,  # rad/s, |zeta_dot| of eq. (13)
    "capture_tolerance": 0.01,  # m
    "singularity_measure": "S",  # the paper's eq. (18), not the scale-free default
    "singularity_threshold": 5.0,  # S of eq. (18), kg m^2
    "max_joint_rate": 2.0,  # rad/s, second singularity watch
    "position_gain": 1.0,  # 1/s, drift feedback on the planned end-effector position
    "hdc_max_time": 60.0,  # s
    "gjm_duration": 20.0,  # s, the hybrid's total plan time
    "settle_time": 5.0,  # s after a task-space plan ends
}


@dataclass(frozen=True)
class PaperSetup:
    """Per-model settings of the experiment.

    Attributes
    ----------
    start : tuple of float (n,)
        Start joint angles, rad (base at rest at the origin).
    target : tuple of float (2,) or (3,)
        End-effector target, m, inertial frame.
    window : float
        Algorithm 1's ``dt``, s.
    task_space_T : float
        ``T`` of the task-space quintic, s.
    hybrid : tuple of float (2,)
        Durations of the hybrid's HDC and task-space stages, s.
    output_dt : float
        Sampling interval of the recorded series, s.
    parameters : dict
        Entries of :data:`OUR_PARAMETERS` that differ for this model.
    description : str
        One line for ``summary.md``.

    The PD gains are the model's own (:func:`reactionless.model.default_gains`).
    """

    start: tuple[float, ...]
    target: tuple[float, ...]
    window: float
    task_space_T: float
    hybrid: tuple[float, float]
    output_dt: float
    parameters: dict = field(default_factory=dict)
    description: str = ""


#: The experiment's settings per built-in model. ``satellite-7dof`` uses the documented
#: start/target pair (README, "Spatial arms"), the tool point 0.32 m from the target.
PAPER_SETUPS: dict[str, PaperSetup] = {
    "paper-planar3": PaperSetup(
        tuple(PAPER_START), tuple(PAPER_TARGET), PAPER_WINDOW, PAPER_TASK_SPACE_T,
        PAPER_HYBRID, 0.01, {},
        "the paper's 3-link planar arm on a 500 kg satellite",
    ),
    "satellite-7dof": PaperSetup(
        (0.3, 0.7, -0.4, 1.3, 0.5, 0.8, 0.2), (1.194, 0.163, -1.328), 5.0, 30.0,
        (15.0, 10.0), 0.05,
        {"primitive_speed": 0.2, "singularity_threshold": 10.0, "gjm_duration": 25.0},
        "a 7-DOF arm (41 kg) on a 400 kg satellite, the documented start/target pair",
    ),
}


def paper_setup(model: str) -> PaperSetup:
    """The :class:`PaperSetup` of ``model``.

    Raises
    ------
    ScenarioError
        If the experiment has no settings for ``model``.
    """
    if model not in PAPER_SETUPS:
        raise ScenarioError(
            f"model: no paper experiment for '{model}'; available: "
            f"{', '.join(PAPER_SETUPS)}"
        )
    return PAPER_SETUPS[model]


#: The strategies of the experiment: output folder / metrics key -> strategy kind.
STRATEGY_KINDS = {"hdc": "hdc", "task_space": "task-space", "hybrid": "hybrid", "gjm": "gjm"}

#: The paper's figures and claims use its PD law (14); the same four runs are repeated with
#: the default tracking law, under these keys (suffix ``-ct``).
PAPER_TRACKING = "pd"
DEFAULT_TRACKING = "computed-torque"
CT_SUFFIX = "-ct"

#: Each run's share of the experiment's progress (about its share of the wall time); the
#: runs start in this order, the longest first.
RUN_WEIGHTS = {"hdc": 0.08, "task_space": 0.03, "hybrid": 0.08, "gjm": 0.02,
               "hdc-ct": 0.2, "task_space-ct": 0.1, "hybrid-ct": 0.3, "gjm-ct": 0.09}


def paper_scenarios(model: str = "paper-planar3", *, overrides: dict | None = None,
                    setup: PaperSetup | None = None, computed_torque: bool = False
                    ) -> dict[str, Scenario]:
    """The four scenarios of the experiment, keyed as in :data:`STRATEGY_KINDS`.

    They track with the paper's PD law (14) (``[control] tracking = "pd"``); with
    ``computed_torque`` the same four follow with the default law, keyed ``KEY-ct``.

    Parameters
    ----------
    model : str
        A built-in model with an entry in :data:`PAPER_SETUPS`.
    overrides : dict, optional
        Replaces entries of :data:`OUR_PARAMETERS` (after the model's own).
    setup : PaperSetup, optional
        Replaces the model's entry of :data:`PAPER_SETUPS` (for instance a shorter run).
    """
    setup = setup or paper_setup(model)
    p = {**OUR_PARAMETERS, **setup.parameters, **(overrides or {})}

    def pick(*names: str) -> dict:
        return {name: p[name] for name in names}

    common = {"target": list(setup.target), **pick("capture_tolerance")}
    hdc = {"window": setup.window, **pick("primitive_speed")}
    tracked = pick("position_gain", "settle_time")
    watched = {**pick("singularity_measure", "singularity_threshold", "max_joint_rate"),
               **tracked}
    strategies = {
        "hdc": {"kind": "hdc", **common, **hdc, "max_time": p["hdc_max_time"]},
        "task_space": {"kind": "task-space", **common, "duration": setup.task_space_T, **watched},
        "hybrid": {"kind": "hybrid", **common, "hdc_duration": setup.hybrid[0],
                   "task_space_duration": setup.hybrid[1], **hdc, **watched},
        "gjm": {"kind": "gjm", **common, "duration": p["gjm_duration"], **tracked},
    }
    laws = [("", PAPER_TRACKING)] + ([(CT_SUFFIX, DEFAULT_TRACKING)] if computed_torque else [])
    return {key + suffix: Scenario.from_dict({  # [control]: the model's own gains
        "model": {"builtin": model}, "initial": {"q": list(setup.start)}, "strategy": strategy,
        "control": {"tracking": law}, "simulation": {"output_dt": setup.output_dt}},
        source=f"paper:{key + suffix}")
        for suffix, law in laws for key, strategy in strategies.items()}


@dataclass
class PaperRun:
    """What :func:`run_paper` produced."""

    out_dir: Path
    results: dict[str, SimulationResult]
    claims: dict
    document: dict
    figures: list[Path] = field(default_factory=list)
    wall_time_s: float = 0.0


def run_paper(out_dir: str | Path, *, model: str = "paper-planar3", overrides: dict | None = None,
              setup: PaperSetup | None = None, figures: bool = True,
              progress: Callable[[float, str], None] | None = None,
              log: Callable[[str], None] | None = None, workers: int | None = None) -> PaperRun:
    """Run the experiments and write everything into ``out_dir`` (atomically).

    Parameters
    ----------
    out_dir : str or Path
        Output folder; replaced if it holds an earlier ``paper`` output.
    model : str
        Built-in model name, a key of :data:`PAPER_SETUPS`.
    overrides : dict, optional
        Replacements for :data:`OUR_PARAMETERS`.
    setup : PaperSetup, optional
        Replaces the model's entry of :data:`PAPER_SETUPS`.
    figures : bool
        Write the PNG figures (fig02 ... fig13 and fig_comparison).
    progress, log : callable, optional
        Progress ``(fraction, message)`` and planner-decision hooks.
    workers : int, optional
        Processes for the four runs and the figures (None: every core; 1: all in this
        process). The runs start longest first (:data:`RUN_WEIGHTS`); the outputs are the
        same for any number of workers.
    """
    start = time.perf_counter()
    setup = setup or paper_setup(model)
    params = {**OUR_PARAMETERS, **setup.parameters, **(overrides or {})}
    scenarios = paper_scenarios(model, overrides=overrides, setup=setup, computed_torque=True)
    longest = sorted(scenarios, key=lambda key: -RUN_WEIGHTS.get(key, 0.0))
    with atomic_directory(out_dir) as tmp:
        results, paths = run_scenarios_with_figures(
            {key: scenarios[key] for key in longest}, tmp,
            workers=worker_count(workers, len(scenarios)), target=_target_3d(setup.target),
            figures=figures, progress=progress, weights=RUN_WEIGHTS, log=log)
        results = {key: results[key] for key in scenarios}
        claims = evaluate_claims(results, target=setup.target)
        wall = time.perf_counter() - start
        document = {key: {**result.metrics, "controller": _controller(result)}
                    for key, result in results.items()}
        document["claims"] = claims
        document["settings"] = _settings(model, setup, params, scenarios, results)
        document["wall_time_s"] = wall
        document["versions"] = provenance()
        (tmp / "metrics.json").write_text(json.dumps(jsonable(document), indent=2, allow_nan=False))
        (tmp / "summary.md").write_text(
            summary_markdown(results, claims, wall, model=model, setup=setup, parameters=params)
        )
    if progress is not None:
        progress(1.0, "done")
    written = [Path(out_dir) / path.name for path in paths]
    return PaperRun(Path(out_dir), results, claims, document, written, wall)


def _controller(result: SimulationResult) -> str:
    """The tracking law a run used (``"pd"`` or ``"computed-torque"``)."""
    return result.settings["control"]["law"]


def _target_3d(target) -> np.ndarray:
    """``target`` ([x, y] or [x, y, z], m) as a point (3,), m (z = 0 for a planar one)."""
    point = np.asarray(target, dtype=float)
    return np.append(point, 0.0) if point.shape == (2,) else point


def _settings(model: str, setup: PaperSetup, params: dict, scenarios: dict[str, Scenario],
              results: dict[str, SimulationResult]) -> dict:
    """The ``settings`` entry of ``metrics.json``: what the experiment ran with."""
    control = scenarios["hdc"].resolved()["control"]
    return {
        "model": model,
        "start_q_rad": list(setup.start),
        "target_m": list(setup.target),
        "kp": control["kp"],
        "kd": control["kd"],
        "window_s": setup.window,
        "task_space_T_s": setup.task_space_T,
        "hybrid_stages_s": list(setup.hybrid),
        "output_dt_s": setup.output_dt,
        "our_parameters": params,
        "integrator": results["hdc"].settings.get("integrator"),
    }


# ---------------------------------------------------------------------- claims
_W = "max_base_angular_velocity_change_rad_s"


@dataclass(frozen=True)
class Measured:
    """The numbers the claims are checked with.

    Attributes
    ----------
    hdc, ts, hy, gjm : dict
        ``metrics`` of the HDC, task-space, hybrid and GJM runs.
    start_distance_m : float
        End-effector distance from the target at the start, m.
    mean_step_first_half_s, mean_step_second_half_s : float or None
        Mean length of HDC's planning steps (``t_best - t_start``) in the first and the
        second half of its primitive sequence, s (None with fewer than two steps).
    angular_velocity_ratio : float or None
        Hybrid's over HDC's maximum change of base angular velocity.
    attitude_ratio : float or None
        GJM's over the hybrid's base attitude change.
    """

    hdc: dict
    ts: dict
    hy: dict
    gjm: dict
    start_distance_m: float
    mean_step_first_half_s: float | None
    mean_step_second_half_s: float | None
    angular_velocity_ratio: float | None
    attitude_ratio: float | None

    @classmethod
    def from_results(cls, results: dict[str, SimulationResult], target) -> Measured:
        """Measure ``results`` (keyed as :data:`STRATEGY_KINDS`) against ``target`` (m)."""
        m = {key: result.metrics for key, result in results.items()}
        hdc, hy = m["hdc"], m["hybrid"]
        start = float(np.linalg.norm(results["hdc"].ee_position[0] - _target_3d(target)))
        sequence = results["hdc"].info.get("primitive_sequence") or []
        steps = [d["t_best_s"] - d["t_start_s"] for d in sequence]
        half = len(steps) // 2
        return cls(
            hdc, m["task_space"], hy, m["gjm"], start,
            float(np.mean(steps[:half])) if half else None,
            float(np.mean(steps[half:])) if half else None,
            _ratio(hy[_W], hdc[_W]),
            _ratio(m["gjm"]["base_attitude_change_rad"], hy["base_attitude_change_rad"]),
        )


@dataclass(frozen=True)
class Check:
    """One check of a claim: what it checks, whether it holds, the numbers it reports."""

    description: str
    holds: Callable[[Measured], object]
    numbers: Callable[[Measured], dict]


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims (NOTES.md): its key, its text and the checks it is split into."""

    key: str
    text: str
    checks: tuple[Check, ...]


def _steps_shorten(m: Measured) -> bool:
    first, second = m.mean_step_first_half_s, m.mean_step_second_half_s
    return second is not None and first is not None and second < first


def _singular_near_25_s(m: Measured) -> bool:
    t = m.ts.get("plan_stop_time_s")
    return t is not None and abs(t - 25.0) <= 5.0


#: The plan's stops that claim 2 counts as running into the singularity: its S below the
#: threshold, or its joint-rate watch (the rates of eq. 16 grow without bound as S -> 0).
SINGULAR_STOPS = ("singular", "rate_limit")


def _plan_S_at_threshold(m: Measured) -> bool:
    S, threshold = m.ts.get("plan_final_singularity_index"), m.ts.get("singularity_threshold")
    return S is not None and threshold is not None and S <= threshold * (1 + 1e-6)


def _plan_numbers(m: Measured) -> dict:
    return {"status": m.ts["status"], "plan_stop_time_s": m.ts.get("plan_stop_time_s"),
            "plan_final_singularity_index": m.ts.get("plan_final_singularity_index"),
            "singularity_threshold": m.ts.get("singularity_threshold")}


def _captures(run: str, *extra: str) -> Check:
    """The check that the run ``run`` (a :class:`Measured` field) captures the target.

    It reports the run's status, capture time and the metrics ``extra``.
    """

    def numbers(m: Measured) -> dict:
        metrics = getattr(m, run)
        return {"status": metrics["status"], "capture_time_s": metrics.get("capture_time_s"),
                **{name: metrics.get(name) for name in extra}}

    return Check("captures the target", lambda m: getattr(m, run)["captured"], numbers)


#: The paper's four claims and their checks, in the order of ``metrics.json``.
CLAIMS: tuple[Claim, ...] = (
    Claim("1_hdc", (
        "HDC reaches the neighbourhood of the target, but switching between primitives "
        "grows near the target, joint rates jump and torques are non-smooth; HDC cannot "
        "always reach the final position."), (
        Check("gets to the neighbourhood (closest approach below half the start distance)",
              lambda m: m.hdc["min_position_error_m"] < 0.5 * m.start_distance_m,
              lambda m: {"min_position_error_m": m.hdc["min_position_error_m"],
                         "start_distance_m": m.start_distance_m}),
        Check("does not capture the target",
              lambda m: not m.hdc["captured"],
              lambda m: {"status": m.hdc["status"], "captured": m.hdc["captured"]}),
        Check("planning steps get shorter (switching more frequent) as it nears the target",
              _steps_shorten,
              lambda m: {"mean_step_first_half_s": m.mean_step_first_half_s,
                         "mean_step_second_half_s": m.mean_step_second_half_s,
                         "primitive_switches": m.hdc.get("primitive_switches")}),
        Check("torques jump more than the hybrid's",
              lambda m: m.hdc["max_torque_jump_nm"] > m.hy["max_torque_jump_nm"],
              lambda m: {"hdc_max_torque_jump_nm": m.hdc["max_torque_jump_nm"],
                         "hybrid_max_torque_jump_nm": m.hy["max_torque_jump_nm"]}),
    )),
    Claim("2_task_space", (
        "Task-space control from the same start runs into a singularity (S -> 0) at about "
        "25 s of a 30 s plan, with torques growing without bound."), (
        Check("the plan stops at the singularity (its S below the threshold, status "
              "singular) or on the joint-rate watch guarding it (rate_limit)",
              lambda m: m.ts["status"] in SINGULAR_STOPS,
              _plan_numbers),
        Check("the plan's S is at (or below) the threshold where it stops",
              _plan_S_at_threshold,
              _plan_numbers),
        Check("at about 25 s (within 5 s)",
              _singular_near_25_s,
              lambda m: {"plan_stop_time_s": m.ts.get("plan_stop_time_s"),
                         "paper_time_s": 25.0}),
    )),
    Claim("3_hybrid", (
        "The hybrid reaches the target, keeps S away from zero, gives continuous torques, "
        "and its maximum change of base angular velocity is about half that of HDC."), (
        _captures("hy", "final_position_error_m"),
        Check("S stays above the singularity threshold",
              lambda m: m.hy["min_singularity_index"] >= m.hy.get("singularity_threshold", 0.0),
              lambda m: {"min_singularity_index": m.hy["min_singularity_index"],
                         "threshold": m.hy.get("singularity_threshold")}),
        Check("torques smoother than HDC's (smaller largest jump between samples)",
              lambda m: m.hy["max_torque_jump_nm"] < m.hdc["max_torque_jump_nm"],
              lambda m: {"hybrid_max_torque_jump_nm": m.hy["max_torque_jump_nm"],
                         "hdc_max_torque_jump_nm": m.hdc["max_torque_jump_nm"]}),
        Check("max base angular-velocity change at most about half of HDC's (<= 0.6)",
              lambda m: m.angular_velocity_ratio is not None and m.angular_velocity_ratio <= 0.6,
              lambda m: {"hybrid_rad_s": m.hy[_W], "hdc_rad_s": m.hdc[_W],
                         "ratio": m.angular_velocity_ratio}),
    )),
    Claim("4_gjm", (
        "Conventional GJM-based resolved motion rate control reaches the target but rotates "
        "the base."), (
        _captures("gjm"),
        Check("rotates the base at least 10x more than the hybrid",
              lambda m: m.attitude_ratio is not None and m.attitude_ratio >= 10.0,
              lambda m: {"gjm_base_attitude_change_rad": m.gjm["base_attitude_change_rad"],
                         "hybrid_base_attitude_change_rad": m.hy["base_attitude_change_rad"],
                         "ratio": m.attitude_ratio}),
    )),
)


def evaluate_claims(results: dict[str, SimulationResult], *, target=PAPER_TARGET) -> dict:
    """Check the paper's four claims (:data:`CLAIMS`) against the measured numbers.

    Each claim has its ``text``, the ``checks`` it was split into (each with the numbers it
    used and ``holds``), and ``holds`` (all checks hold). ``target`` ([x, y] or [x, y, z],
    m) is the experiment's target (the paper's by default).
    """
    measured = Measured.from_results(results, target)
    out = {}
    for claim in CLAIMS:
        checks = [{"check": c.description, "holds": bool(c.holds(measured)),
                   "numbers": c.numbers(measured)} for c in claim.checks]
        out[claim.key] = {"text": claim.text, "holds": all(c["holds"] for c in checks),
                          "checks": checks}
    return out


def _ratio(a, b):
    if a is None or b is None or b == 0:
        return None
    return float(a / b)


# ---------------------------------------------------------------------- summary
_ROWS = [
    ("controller", "controller", "{}"),
    ("status", "status", "{}"), ("captured", "captured", "{}"),
    ("capture time [s]", "capture_time_s", "{:.2f}"),
    ("final error [m]", "final_position_error_m", "{:.4f}"),
    ("closest approach [m]", "min_position_error_m", "{:.4f}"),
    ("base attitude change [deg]", "base_attitude_change_rad", "deg"),
    ("max base ang. vel. change [deg/s]", _W, "deg"),
    ("peak coupling momentum [N m s]", "peak_coupling_momentum_nms", "{:.3g}"),
    ("max |torque| [N m]", "max_abs_torque_nm", "{:.3g}"),
    ("max torque jump [N m]", "max_torque_jump_nm", "{:.3g}"),
    ("min singularity index S", "min_singularity_index", "{:.3g}"),
    ("singular at [s]", "singular_time_s", "{:.2f}"),
    ("plan stopped at [s]", "plan_stop_time_s", "{:.2f}"),
    ("primitive switches", "primitive_switches", "{}"), ("simulated [s]", "duration_s", "{:.2f}"),
    ("wall time, planning and simulation [s]", "wall_time_s", "{:.2f}"),
]


def _fmt(value, fmt: str) -> str:
    if value is None:
        return "-"
    if fmt == "deg":
        return f"{np.degrees(value):.4g}"
    try:
        return fmt.format(value)
    except (TypeError, ValueError):
        return str(value)


def summary_markdown(results: dict[str, SimulationResult], claims: dict, wall: float, *,
                     model: str = "paper-planar3", setup: PaperSetup | None = None,
                     parameters: dict | None = None) -> str:
    """The ``summary.md`` table: one column per strategy, then the claims.

    For a model other than the paper robot a paragraph after the title names the model, the
    start/target pair and its settings (the paper robot's summary is unchanged).
    """
    parameters = parameters if parameters is not None else OUR_PARAMETERS
    title = "# Reactionless capture: the paper's experiments"
    lines = [title, ""]
    if model != "paper-planar3":
        lines = [f"{title} on `{model}`", "", _model_paragraph(model, setup or paper_setup(model)),
                 ""]
    lines += [*_metrics_table(results), "", "## The paper's claims", "", *_claim_lines(claims),
              "", f"Total wall time {wall:.1f} s. Parameters the paper leaves out: "
              + ", ".join(f"{k} = {v}" for k, v in parameters.items()) + "."]
    return "\n".join(lines) + "\n"


def _model_paragraph(model: str, setup: PaperSetup) -> str:
    """The paragraph that names a model other than the paper robot and its settings."""
    return (
        f"Model `{model}` ({setup.description}), not the paper's robot: start "
        f"q0 = {list(setup.start)} rad (base at rest at the origin), target "
        f"{list(setup.target)} m, HDC window {setup.window:g} s, task-space T = "
        f"{setup.task_space_T:g} s, hybrid {setup.hybrid[0]:g} s HDC + "
        f"{setup.hybrid[1]:g} s task space, samples every {setup.output_dt:g} s, the "
        "model's default per-joint PD gains. The claims keep the paper's texts; the "
        "numbers are this model's."
    )


def _metrics_table(results: dict[str, SimulationResult]) -> list[str]:
    """The table of :data:`_ROWS`, one column per strategy (Markdown lines)."""
    keys = list(results)

    def row(cells) -> str:
        return "| " + " | ".join(markdown_cell(c) for c in cells) + " |"

    lines = [row(["metric", *keys]), "|---|" + "---|" * len(keys)]
    for label, name, fmt in _ROWS:
        cells = [_fmt(_controller(results[k]) if name == "controller"
                      else results[k].metrics.get(name), fmt) for k in keys]
        lines.append(row([label, *cells]))
    return lines


def markdown_cell(text) -> str:
    """``text`` as one Markdown table cell: backslashes and pipes escaped, one line."""
    one_line = " ".join(str(text).split())
    return one_line.replace("\\", "\\\\").replace("|", "\\|")


def _claim_lines(claims: dict) -> list[str]:
    """Each claim with its verdict and text, then its checks as a task list (Markdown)."""
    lines = []
    for key, c in claims.items():
        lines.append(f"- **{key}**: {'holds' if c['holds'] else 'does NOT hold'}. {c['text']}")
        for ch in c["checks"]:
            nums = ", ".join(f"{k} = {_short(v)}" for k, v in ch["numbers"].items())
            lines.append(f"  - [{'x' if ch['holds'] else ' '}] {ch['check']} ({nums})")
    return lines


def _short(v):
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)
