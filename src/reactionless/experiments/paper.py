"""The paper's three experiments and the GJM baseline, from one call.

:func:`run_paper` runs, on the built-in paper robot from the paper's start
(``q = [-1.3, 2.9, 2.6]`` rad) to its target (``[2.8, -0.5]`` m) with ``Kp = 49``,
``Kd = 14``: HDC (window 5 s), task-space control (``T = 30`` s), the hybrid (10 s + 10 s)
and the conventional GJM-based resolved motion rate control; it writes each run like
``reactionless run`` does, the paper's figures, a ``metrics.json`` with one entry per
strategy and a ``claims`` entry that checks the paper's four claims (NOTES.md) against the
measured numbers, and a ``summary.md`` table.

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

from reactionless.math import jsonable
from reactionless.plots import paper_figures
from reactionless.scenario import Scenario, atomic_directory, write_run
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
    "singularity_threshold": 5.0,  # S of eq. (18), kg m^2
    "max_joint_rate": 2.0,  # rad/s, second singularity watch
    "position_gain": 1.0,  # 1/s, drift feedback on the planned end-effector position
    "hdc_max_time": 60.0,  # s
    "gjm_duration": 20.0,  # s, the hybrid's total plan time
    "settle_time": 5.0,  # s after a task-space plan ends
}

#: The strategies of the experiment: output folder / metrics key -> strategy kind.
STRATEGY_KINDS = {"hdc": "hdc", "task_space": "task-space", "hybrid": "hybrid", "gjm": "gjm"}


def paper_scenarios(
    model: str = "paper-planar3", *, overrides: dict | None = None
) -> dict[str, Scenario]:
    """The four scenarios of the experiment, keyed as in :data:`STRATEGY_KINDS`.

    ``overrides`` replaces entries of :data:`OUR_PARAMETERS`.
    """
    p = {**OUR_PARAMETERS, **(overrides or {})}
    common = {"target": PAPER_TARGET, "capture_tolerance": p["capture_tolerance"]}
    strategies = {
        "hdc": {"kind": "hdc", **common, "window": PAPER_WINDOW,
                "primitive_speed": p["primitive_speed"], "max_time": p["hdc_max_time"]},
        "task_space": {"kind": "task-space", **common, "duration": PAPER_TASK_SPACE_T,
                       "singularity_threshold": p["singularity_threshold"],
                       "max_joint_rate": p["max_joint_rate"],
                       "position_gain": p["position_gain"], "settle_time": p["settle_time"]},
        "hybrid": {"kind": "hybrid", **common, "hdc_duration": PAPER_HYBRID[0],
                   "task_space_duration": PAPER_HYBRID[1], "window": PAPER_WINDOW,
                   "primitive_speed": p["primitive_speed"],
                   "singularity_threshold": p["singularity_threshold"],
                   "max_joint_rate": p["max_joint_rate"],
                   "position_gain": p["position_gain"], "settle_time": p["settle_time"]},
        "gjm": {"kind": "gjm", **common, "duration": p["gjm_duration"],
                "position_gain": p["position_gain"], "settle_time": p["settle_time"]},
    }
    out = {}
    for key, strategy in strategies.items():
        data = {
            "model": {"builtin": model},
            "initial": {"q": PAPER_START},
            "strategy": strategy,
            "control": {"kp": 49.0, "kd": 14.0},
            "simulation": {"output_dt": 0.01},
        }
        out[key] = Scenario.from_dict(data, source=f"paper:{key}")
    return out


@dataclass
class PaperRun:
    """What :func:`run_paper` produced."""

    out_dir: Path
    results: dict[str, SimulationResult]
    claims: dict
    document: dict
    figures: list[Path] = field(default_factory=list)
    wall_time_s: float = 0.0


def run_paper(
    out_dir: str | Path,
    *,
    model: str = "paper-planar3",
    overrides: dict | None = None,
    figures: bool = True,
    progress: Callable[[float, str], None] | None = None,
    log: Callable[[str], None] | None = None,
) -> PaperRun:
    """Run the experiments and write everything into ``out_dir`` (atomically).

    Parameters
    ----------
    out_dir : str or Path
        Output folder; replaced if it holds an earlier ``paper`` output.
    model : str
        Built-in model name.
    overrides : dict, optional
        Replacements for :data:`OUR_PARAMETERS`.
    figures : bool
        Write the PNG figures (fig02 ... fig13 and fig_comparison).
    progress, log : callable, optional
        Progress ``(fraction, message)`` and planner-decision hooks.
    """
    start = time.perf_counter()
    scenarios = paper_scenarios(model, overrides=overrides)
    weights = {"hdc": 0.4, "task_space": 0.1, "hybrid": 0.35, "gjm": 0.05}
    results: dict[str, SimulationResult] = {}
    with atomic_directory(out_dir) as tmp:
        done = 0.0
        for key, scenario in scenarios.items():

            def sub_progress(fraction, message, _done=done, _w=weights[key], _key=key):
                if progress is not None:
                    progress(_done + _w * fraction, f"{_key}: {message}")

            if log is not None:
                log(f"--- {key} ({scenario.kind})")
            result = scenario.run(progress=sub_progress, log=log)
            results[key] = result
            write_run(result, scenario, tmp / key)
            done += weights[key]
        if progress is not None:
            progress(0.95, "figures")
        written = []
        if figures:
            target = np.append(np.asarray(PAPER_TARGET, float), 0.0)
            written = [Path(out_dir) / p.name for p in paper_figures(results, tmp, target=target)]
        claims = evaluate_claims(results)
        wall = time.perf_counter() - start
        document = {key: results[key].metrics for key in results}
        document["claims"] = claims
        document["settings"] = {
            "model": model,
            "start_q_rad": PAPER_START,
            "target_m": PAPER_TARGET,
            "kp": 49.0,
            "kd": 14.0,
            "window_s": PAPER_WINDOW,
            "task_space_T_s": PAPER_TASK_SPACE_T,
            "hybrid_stages_s": list(PAPER_HYBRID),
            "our_parameters": {**OUR_PARAMETERS, **(overrides or {})},
            "integrator": results["hdc"].settings.get("integrator"),
        }
        document["wall_time_s"] = wall
        document["versions"] = provenance()
        (tmp / "metrics.json").write_text(json.dumps(jsonable(document), indent=2, allow_nan=False))
        (tmp / "summary.md").write_text(summary_markdown(results, claims, wall))
    if progress is not None:
        progress(1.0, "done")
    return PaperRun(Path(out_dir), results, claims, document, written, wall)


# ---------------------------------------------------------------------- claims
def _intervals(result: SimulationResult) -> list[float]:
    seq = result.info.get("primitive_sequence") or []
    return [d["t_best_s"] - d["t_start_s"] for d in seq]


def evaluate_claims(results: dict[str, SimulationResult]) -> dict:
    """Check the paper's four claims (NOTES.md) against the measured numbers.

    Each claim has its ``text``, the ``checks`` it was split into (each with the numbers it
    used and ``holds``), and ``holds`` (all checks hold).
    """
    m = {k: r.metrics for k, r in results.items()}
    hdc, ts, hy, gjm = m["hdc"], m["task_space"], m["hybrid"], m["gjm"]
    d0 = float(np.linalg.norm(results["hdc"].ee_position[0] - np.append(PAPER_TARGET, 0.0)))
    steps = _intervals(results["hdc"])
    half = len(steps) // 2
    early = float(np.mean(steps[:half])) if half else None
    late = float(np.mean(steps[half:])) if half else None

    def check(what, holds, **numbers):
        return {"check": what, "holds": bool(holds), "numbers": numbers}

    def claim(text, checks):
        return {"text": text, "holds": all(c["holds"] for c in checks), "checks": checks}

    ratio_w = _ratio(hy["max_base_angular_velocity_change_rad_s"],
                     hdc["max_base_angular_velocity_change_rad_s"])
    ratio_att = _ratio(gjm["base_attitude_change_rad"], hy["base_attitude_change_rad"])
    claims = {
        "1_hdc": claim(
            "HDC reaches the neighbourhood of the target, but switching between primitives "
            "grows near the target, joint rates jump and torques are non-smooth; HDC cannot "
            "always reach the final position.",
            [
                check("gets to the neighbourhood (closest approach below half the start "
                      "distance)", hdc["min_position_error_m"] < 0.5 * d0,
                      min_position_error_m=hdc["min_position_error_m"], start_distance_m=d0),
                check("does not capture the target", not hdc["captured"],
                      status=hdc["status"], captured=hdc["captured"]),
                check("planning steps get shorter (switching more frequent) as it nears the "
                      "target", late is not None and early is not None and late < early,
                      mean_step_first_half_s=early, mean_step_second_half_s=late,
                      primitive_switches=hdc.get("primitive_switches")),
                check("torques jump more than the hybrid's",
                      hdc["max_torque_jump_nm"] > hy["max_torque_jump_nm"],
                      hdc_max_torque_jump_nm=hdc["max_torque_jump_nm"],
                      hybrid_max_torque_jump_nm=hy["max_torque_jump_nm"]),
            ],
        ),
        "2_task_space": claim(
            "Task-space control from the same start runs into a singularity (S -> 0) at "
            "about 25 s of a 30 s plan, with torques growing without bound.",
            [
                check("stops at a singular configuration", ts["status"] == "singular",
                      status=ts["status"], singular_time_s=ts.get("singular_time_s")),
                check("at about 25 s (within 5 s)",
                      ts.get("singular_time_s") is not None
                      and abs(ts["singular_time_s"] - 25.0) <= 5.0,
                      singular_time_s=ts.get("singular_time_s"), paper_time_s=25.0),
            ],
        ),
        "3_hybrid": claim(
            "The hybrid reaches the target, keeps S away from zero, gives continuous torques, "
            "and its maximum change of base angular velocity is about half that of HDC.",
            [
                check("captures the target", hy["captured"], status=hy["status"],
                      capture_time_s=hy.get("capture_time_s"),
                      final_position_error_m=hy.get("final_position_error_m")),
                check("S stays above the singularity threshold",
                      hy["min_singularity_index"] >= hy.get("singularity_threshold", 0.0),
                      min_singularity_index=hy["min_singularity_index"],
                      threshold=hy.get("singularity_threshold")),
                check("torques smoother than HDC's (smaller largest jump between samples)",
                      hy["max_torque_jump_nm"] < hdc["max_torque_jump_nm"],
                      hybrid_max_torque_jump_nm=hy["max_torque_jump_nm"],
                      hdc_max_torque_jump_nm=hdc["max_torque_jump_nm"]),
                check("max base angular-velocity change at most about half of HDC's (<= 0.6)",
                      ratio_w is not None and ratio_w <= 0.6,
                      hybrid_rad_s=hy["max_base_angular_velocity_change_rad_s"],
                      hdc_rad_s=hdc["max_base_angular_velocity_change_rad_s"], ratio=ratio_w),
            ],
        ),
        "4_gjm": claim(
            "Conventional GJM-based resolved motion rate control reaches the target but "
            "rotates the base.",
            [
                check("captures the target", gjm["captured"], status=gjm["status"],
                      capture_time_s=gjm.get("capture_time_s")),
                check("rotates the base at least 10x more than the hybrid",
                      ratio_att is not None and ratio_att >= 10.0,
                      gjm_base_attitude_change_rad=gjm["base_attitude_change_rad"],
                      hybrid_base_attitude_change_rad=hy["base_attitude_change_rad"],
                      ratio=ratio_att),
            ],
        ),
    }
    return claims


def _ratio(a, b):
    if a is None or b is None or b == 0:
        return None
    return float(a / b)


# ---------------------------------------------------------------------- summary
_ROWS = [
    ("status", "status", "{}"),
    ("captured", "captured", "{}"),
    ("capture time [s]", "capture_time_s", "{:.2f}"),
    ("final error [m]", "final_position_error_m", "{:.4f}"),
    ("closest approach [m]", "min_position_error_m", "{:.4f}"),
    ("base attitude change [deg]", "base_attitude_change_rad", "deg"),
    ("max base ang. vel. change [deg/s]", "max_base_angular_velocity_change_rad_s", "deg"),
    ("peak coupling momentum [N m s]", "peak_coupling_momentum_nms", "{:.3g}"),
    ("max |torque| [N m]", "max_abs_torque_nm", "{:.3g}"),
    ("max torque jump [N m]", "max_torque_jump_nm", "{:.3g}"),
    ("min singularity index S", "min_singularity_index", "{:.3g}"),
    ("singular at [s]", "singular_time_s", "{:.2f}"),
    ("primitive switches", "primitive_switches", "{}"),
    ("simulated [s]", "duration_s", "{:.2f}"),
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


def summary_markdown(results: dict[str, SimulationResult], claims: dict, wall: float) -> str:
    """The ``summary.md`` table: one column per strategy, then the claims."""
    keys = list(results)
    lines = ["# Reactionless capture: the paper's experiments", ""]
    lines.append("| metric | " + " | ".join(keys) + " |")
    lines.append("|---|" + "---|" * len(keys))
    for label, name, fmt in _ROWS:
        cells = [_fmt(results[k].metrics.get(name), fmt) for k in keys]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += ["", "## The paper's claims", ""]
    for key, c in claims.items():
        lines.append(f"- **{key}**: {'holds' if c['holds'] else 'does NOT hold'}. {c['text']}")
        for ch in c["checks"]:
            nums = ", ".join(f"{k} = {_short(v)}" for k, v in ch["numbers"].items())
            lines.append(f"  - [{'x' if ch['holds'] else ' '}] {ch['check']} ({nums})")
    lines += ["", f"Total wall time {wall:.1f} s. Parameters the paper leaves out: "
              + ", ".join(f"{k} = {v}" for k, v in OUR_PARAMETERS.items()) + "."]
    return "\n".join(lines) + "\n"


def _short(v):
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)
