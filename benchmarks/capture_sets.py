"""Seeded benchmark sets of capture cases, run through the project's strategies.

A case is a start configuration (at rest, the base at the origin, identity attitude) and a
target point. :func:`cases` draws them, for one arm of ``benchmarks/arms.py``, as a pure
function of (arm, seed, count): case ``i`` uses the generator of child ``i`` of
``numpy.random.SeedSequence(seed)`` (so a smaller count gives a prefix of a larger one).

* **Start.** Cases 0, 3, 6, ... start from the arm's documented starts in turn; the
  others from a configuration drawn uniformly within the joint limits (each limit pulled
  in by :data:`LIMIT_MARGIN` of its range; unlimited joints within +-pi).
* **Target.** A goal configuration drawn the same way; the target is where the
  end-effector is at that configuration with the base attitude unchanged and the system
  CoM where it starts (zero momentum:
  ``ZeroMomentumKinematics(model, start).terms([start attitude, q_goal]).ee``), so a
  reactionless motion to it exists in principle (the drawn configuration is one).
* **Near targets** (``--distance LO,HI``, m). The goal configuration is drawn around the
  start instead: each joint moved by a uniform share of its range of at most ``f``, ``f``
  log-uniform in :data:`NEAR_SPREAD` (clipped to the pulled-in limits), and a draw kept only
  when its target lies ``LO`` to ``HI`` m from the start end-effector (targets a user picks
  around an arm's reach, e.g. 0.1-0.4 m). Case ids then read
  ``{arm}-s{seed}-d{LO}-{HI}-{index:03d}``.
* **Starts at the limits** (``--at-limits``): each random start has one or two of its
  limited joints put on a limit or within :data:`AT_LIMIT_INSET` rad inside it (half of
  them on it), where a stowed arm rests; case ids read ``{arm}-s{seed}-L...``.
* **Around the documented target** (``--around LO,HI``, m): the issue-style sets of an arm
  with a documented start and target (:attr:`arms.Arm.target`: the paper robot,
  ``satellite-7dof``, the Panda). Every case starts from the first documented start; the
  target is the documented one moved ``LO`` to ``HI`` m (uniform) in a uniform direction
  (in the plane for a planar arm). No goal configuration is drawn: a target out of reach
  is left to the strategies to report (``gjm``'s captures are the reference). Case ids read
  ``{arm}-s{seed}-a{LO}-{HI}-{index:03d}``.
* **Well posed.** A draw is kept when the target is at least :data:`MIN_DISTANCE` m from
  the start end-effector (or within the band); the goal's end-effector lies outside the
  bus box (grown by :data:`BUS_CLEARANCE` m, in the base frame; the arm's links are not
  checked against the bus: no collision model); and at the start and at the goal the
  position rows of the generalized Jacobian ``J_g`` (4) have a smallest singular value of
  at least :data:`MIN_SIGMA` m/rad (not at a kinematic singularity). Otherwise the case
  draws again from its own generator (at most :data:`MAX_DRAWS` times).

The runner runs every (case, strategy) with ``run_strategy(model, start, kind,
{"target": target})``: the strategy's default parameters and the model's default gains
and integrator (no setting per case), on a process pool::

    python benchmarks/capture_sets.py [--arms A,B,...] [--strategies gjm,hybrid,capture]
        [--count N] [--seed S] [--distance LO,HI | --around LO,HI] [--workers 2]
        [--scheduler local | --scheduler tcp://HOST:PORT] [--out benchmarks/results/capture]

``--scheduler`` runs the same tasks on a Dask cluster, as ``reactionless sweep`` does
(:func:`reactionless.experiments.sweep.dask_cluster`: ``local`` starts a ``LocalCluster``
of ``--workers`` processes, an address joins a running one, whose workers need
``reactionless`` and ``example-robot-data`` installed); this file and ``arms.py`` are
uploaded to the workers (``Client.upload_file``), so the arms are built there.

Rows go to ``cases.partial.csv`` as runs finish; at the end it writes ``cases.csv`` (one
row per run, :data:`COLUMNS`), ``summary.json`` and
``summary.md`` (per arm and strategy: captures; for each strategy other than ``gjm``, its
captures within joint limits among gjm's captures, the base-attitude ratio gjm / S on the
cases both captured, the wall time, and the goals of :data:`GOALS`). A strategy that is not
registered is skipped with one line; a run that raises gives a row with status ``error``.
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import time
import tomllib
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from functools import partial
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from arms import FIXED_ARMS, Arm, arm  # noqa: E402

from reactionless import __version__  # noqa: E402
from reactionless.dynamics import kinematic_pass  # noqa: E402
from reactionless.errors import ReactionlessError, ScenarioError  # noqa: E402
from reactionless.experiments.parallel import TaskQueue, drain, executor  # noqa: E402
from reactionless.experiments.sweep import dask_cluster  # noqa: E402
from reactionless.model import PLANAR  # noqa: E402
from reactionless.planning import STRATEGIES, parse_params, run_strategy  # noqa: E402
from reactionless.planning.kinematics import ZeroMomentumKinematics  # noqa: E402
from reactionless.simulation import provenance  # noqa: E402

#: Smallest distance from the start end-effector to the target, m.
MIN_DISTANCE = 0.1
#: Fraction of each joint's range kept clear at both limits when drawing configurations.
LIMIT_MARGIN = 0.05
#: Clearance of the target from the bus box, m.
BUS_CLEARANCE = 0.05
#: Smallest singular value of J_g's position rows at the start and at the goal, m/rad.
MIN_SIGMA = 0.02
#: Range of the largest joint move, as a share of each range, of a near goal (log-uniform).
NEAR_SPREAD = (0.005, 0.3)
#: rad: a start at the limits has its chosen joints this far inside a limit at most.
AT_LIMIT_INSET = 0.05
#: Draws per case before giving up.
MAX_DRAWS = 500
#: Every third case starts from a documented start.
DOCUMENTED_EVERY = 3
#: Tolerance on the joint limits when checking a run, rad.
LIMIT_TOLERANCE = 1e-9

DEFAULT_ARMS = (*FIXED_ARMS, "random6-s1", "planar3-s1")
DEFAULT_STRATEGIES = ("gjm", "hybrid", "capture")
DEFAULT_OUT = Path("benchmarks/results/capture")
BASELINE = "gjm"

#: The goals of a strategy S against gjm, per arm: captures within joint limits among
#: gjm's captures (%), base attitude ratio gjm / S (median and worst), median wall time
#: (s) on the paper robot and on 7-joint arms.
GOALS = {"captures_of_gjm_pct": 90.0, "attitude_ratio": 100.0,
         "median_wall_time_s": {"paper-planar3": 5.0, "7-joint": 20.0}}

#: Columns of ``cases.csv``, in order.
COLUMNS = ("arm", "case_id", "seed", "start_q", "target", "strategy", "status", "captured",
           "capture_time_s", "base_attitude_change_rad", "joint_limits_violated",
           "max_abs_torque_nm", "wall_time_s", "target_distance_m", "final_position_error_m",
           "path_found", "planned_miss_m", "approach_time_s", "follow_up_time_s", "replans",
           "plan_law", "planned_base_turn_rad", "search_evaluations",
           "continuation_evaluations", "gait_knots_estimate", "staged_gait_left_rad",
           "reactionless_reach_ratio", "tracking_feedback", "message", "reused_from")
# how the columns of an earlier run's cases.csv are read back (--reuse); the rest are text
_BOOL_COLUMNS = ("captured", "joint_limits_violated", "path_found")
_INT_COLUMNS = ("seed", "replans", "search_evaluations", "continuation_evaluations",
                "gait_knots_estimate")
_FLOAT_COLUMNS = ("capture_time_s", "base_attitude_change_rad", "max_abs_torque_nm",
                  "wall_time_s", "target_distance_m", "final_position_error_m",
                  "planned_miss_m", "approach_time_s", "follow_up_time_s",
                  "planned_base_turn_rad", "staged_gait_left_rad", "reactionless_reach_ratio")


@dataclass(frozen=True)
class Case:
    """One capture case.

    Attributes
    ----------
    arm : str
        The arm's name (:func:`arms.arm`).
    case_id : str
        ``{arm}-s{seed}-{index:03d}`` (``{arm}-s{seed}-d{LO}-{HI}-{index:03d}`` for a set
        of near targets).
    seed : int
        The root seed of the set; the case's generator is child ``index`` of it.
    index : int
    start_q : tuple of float (n,)
        Start joint angles, rad (at rest, base at the origin, identity attitude).
    start_kind : str
        ``documented``, ``random`` or ``at-limit``.
    goal_q : tuple of float (n,)
        The configuration the target was drawn from, rad (empty for a target drawn
        around the documented one).
    target : tuple of float (3,)
        Target point, m, inertial frame (z = 0 for a planar arm).
    distance_m : float
        Distance from the start end-effector to the target, m.
    """

    arm: str
    case_id: str
    seed: int
    index: int
    start_q: tuple[float, ...]
    start_kind: str
    goal_q: tuple[float, ...]
    target: tuple[float, float, float]
    distance_m: float


def _draw(rng: np.random.Generator, limits: np.ndarray) -> np.ndarray:
    """A configuration (n,) uniform within ``limits`` (n, 2) pulled in by the margin."""
    span = limits[:, 1] - limits[:, 0]
    return rng.uniform(limits[:, 0] + LIMIT_MARGIN * span, limits[:, 1] - LIMIT_MARGIN * span)


def _position_sigma(a: Arm, terms) -> float:
    """Smallest singular value of ``J_g``'s position rows (2 planar, 3 spatial), m/rad."""
    rows = 2 if a.model.kind == PLANAR else 3
    return float(np.linalg.svd(terms.Jg[:rows], compute_uv=False).min())


def _outside_bus(a: Arm, kin: ZeroMomentumKinematics, y: np.ndarray) -> bool:
    """Whether the end-effector at reference ``y`` lies outside the bus box grown by
    :data:`BUS_CLEARANCE` (in the base frame; the cases' base attitude is the identity)."""
    offset = kinematic_pass(a.model, kin.configuration(y)).ee  # the base at the origin
    return bool(np.any(np.abs(offset) > a.bus_half_extents + BUS_CLEARANCE))


def _near(rng: np.random.Generator, limits: np.ndarray, start_q: np.ndarray) -> np.ndarray:
    """A configuration (n,) around ``start_q``: each joint moved by up to ``f`` of its range
    (``f`` log-uniform in :data:`NEAR_SPREAD`), within ``limits`` pulled in by the margin."""
    span = limits[:, 1] - limits[:, 0]
    f = np.exp(rng.uniform(*np.log(NEAR_SPREAD)))
    q = np.asarray(start_q, float) + f * span * rng.uniform(-1.0, 1.0, len(span))
    return np.clip(q, limits[:, 0] + LIMIT_MARGIN * span, limits[:, 1] - LIMIT_MARGIN * span)


def _at_limits(rng: np.random.Generator, model, start_q: np.ndarray) -> np.ndarray:
    """``start_q`` (n,) rad with one or two of its limited joints on or near a limit."""
    lower, upper = model.joint_limits
    limited = np.flatnonzero(np.isfinite(lower) & np.isfinite(upper))
    q = np.array(start_q, dtype=float)
    if not len(limited):
        return q
    for j in rng.choice(limited, size=min(len(limited), int(rng.integers(1, 3))),
                        replace=False):
        inset = 0.0 if rng.uniform() < 0.5 else rng.uniform(0.0, AT_LIMIT_INSET)
        q[j] = lower[j] + inset if rng.uniform() < 0.5 else upper[j] - inset
    return q


def draw_case(a: Arm, seed: int, index: int, child: np.random.SeedSequence,
              distance: tuple[float, float] | None = None, at_limits: bool = False) -> Case:
    """Case ``index`` of arm ``a`` from its generator ``child`` (see the module docstring).

    ``distance``: ``(LO, HI)`` m, a case of near targets (the goal drawn around the start);
    ``at_limits``: random starts with joints on their limits (:func:`_at_limits`).

    Raises
    ------
    ScenarioError
        If no well-posed case is found in :data:`MAX_DRAWS` draws.
    """
    rng = np.random.default_rng(child)
    limits, model = a.sampling_limits, a.model
    for _ in range(MAX_DRAWS):
        if index % DOCUMENTED_EVERY == 0:
            start_q, kind = a.starts[(index // DOCUMENTED_EVERY) % len(a.starts)], "documented"
        elif at_limits:
            start_q, kind = _at_limits(rng, model, _draw(rng, limits)), "at-limit"
        else:
            start_q, kind = _draw(rng, limits), "random"
        goal_q = _draw(rng, limits) if distance is None else _near(rng, limits, start_q)
        start = model.state(start_q)
        kin = ZeroMomentumKinematics(model, start)
        y0 = kin.initial_vector(start)
        y = np.concatenate([y0[: kin.na], goal_q])
        t0, t1 = kin.terms(y0), kin.terms(y)
        target = np.array(t1.ee, dtype=float)
        if model.kind == PLANAR:
            target[2] = 0.0
        d = float(np.linalg.norm(target - t0.ee))
        within = d >= MIN_DISTANCE if distance is None else distance[0] <= d <= distance[1]
        if (within and _outside_bus(a, kin, y)
                and min(_position_sigma(a, t0), _position_sigma(a, t1)) >= MIN_SIGMA):
            band = ("L-" if at_limits else "") + (
                "" if distance is None else f"d{distance[0]:g}-{distance[1]:g}-")
            return Case(a.name, f"{a.name}-s{seed}-{band}{index:03d}", int(seed), index,
                        tuple(float(x) for x in start_q), kind,
                        tuple(float(x) for x in goal_q), tuple(float(x) for x in target), d)
    raise ScenarioError(f"{a.name}: no well-posed case {index} of seed {seed} in {MAX_DRAWS} "
                        "draws")


def draw_around(a: Arm, seed: int, index: int, child: np.random.SeedSequence,
                around: tuple[float, float]) -> Case:
    """Case ``index`` of arm ``a`` around its documented target, from its generator
    ``child``: ``around`` = ``(LO, HI)`` m (see the module docstring)."""
    rng = np.random.default_rng(child)
    start_q = a.starts[0]
    direction = rng.normal(size=2 if a.model.kind == PLANAR else 3)
    offset = np.pad(direction / np.linalg.norm(direction), (0, 3 - len(direction)))
    target = a.target + rng.uniform(*around) * offset
    start = a.model.state(start_q)
    kin = ZeroMomentumKinematics(a.model, start)
    d = float(np.linalg.norm(target - kin.terms(kin.initial_vector(start)).ee))
    return Case(a.name, f"{a.name}-s{seed}-a{around[0]:g}-{around[1]:g}-{index:03d}",
                int(seed), index, tuple(float(x) for x in start_q), "documented", (),
                tuple(float(x) for x in target), d)


def _check_band(name: str, band: tuple[float, float] | None) -> None:
    if band is not None and not 0.0 <= band[0] < band[1]:
        raise ScenarioError(f"{name} band must be 0 <= LO < HI, not {band}")


def cases(arm_or_name: Arm | str, *, seed: int, count: int,
          distance: tuple[float, float] | None = None,
          around: tuple[float, float] | None = None, at_limits: bool = False) -> list[Case]:
    """``count`` seeded capture cases of an arm (a pure function of arm, seed, count and
    ``distance``: ``(LO, HI)`` m for near targets, None for targets anywhere; or
    ``around``: ``(LO, HI)`` m about the arm's documented target, :func:`draw_around`;
    ``at_limits``: random starts with joints on their limits).

    Raises
    ------
    ScenarioError
        If ``count`` is negative, a band is empty or negative, both are given, ``around``
        is asked of an arm without a documented target, or a case cannot be drawn.
    """
    if count < 0:
        raise ScenarioError(f"count must be at least 0, not {count}")
    _check_band("distance", distance)
    _check_band("around", around)
    if distance is not None and around is not None:
        raise ScenarioError("distance and around are two kinds of set: give one")
    if at_limits and around is not None:
        raise ScenarioError("around starts from the documented start: not with at_limits")
    a = arm(arm_or_name) if isinstance(arm_or_name, str) else arm_or_name
    if around is not None and a.target is None:
        raise ScenarioError(f"{a.name} has no documented target to draw targets around")
    children = np.random.SeedSequence(int(seed)).spawn(count)
    if around is not None:
        return [draw_around(a, seed, i, child, around) for i, child in enumerate(children)]
    return [draw_case(a, seed, i, child, distance, at_limits)
            for i, child in enumerate(children)]


# ---------------------------------------------------------------------- one run
def joint_limits_violated(a: Arm, q: np.ndarray) -> bool:
    """Whether joint samples ``q`` (N, n) rad leave the arm's limits (by > 1e-9 rad)."""
    lo, hi = a.limits[:, 0] - LIMIT_TOLERANCE, a.limits[:, 1] + LIMIT_TOLERANCE
    return bool(np.any((q < lo) | (q > hi)))


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}"


def run_case(case: Case, strategy: str, params: dict | None = None) -> dict:
    """Run one (case, strategy) with the strategy's defaults; one row of ``cases.csv``.

    ``params`` adds strategy parameters to the target (the runner gives none: every run at
    the strategy's defaults). ``wall_time_s`` is the run's own (``run_strategy``: planning
    and simulation); a run that raises gives status ``error``, the message, and the time
    until it raised.
    """
    row = {"arm": case.arm, "case_id": case.case_id, "seed": case.seed,
           "start_q": json.dumps([round(x, 6) for x in case.start_q]),
           "target": json.dumps([round(x, 6) for x in case.target]), "strategy": strategy,
           "target_distance_m": case.distance_m, "reused_from": ""}
    started = time.perf_counter()
    try:
        a = arm(case.arm)
        result = run_strategy(a.model, a.model.state(case.start_q), strategy,
                              {"target": list(case.target), **(params or {})})
        m = result.metrics
    except Exception as exc:  # any failure of one run is a row, the others run on
        row.update({"status": "error", "captured": False, "capture_time_s": None,
                    "base_attitude_change_rad": None, "joint_limits_violated": None,
                    "max_abs_torque_nm": None, "final_position_error_m": None,
                    "search_evaluations": None, "continuation_evaluations": None,
                    "gait_knots_estimate": None, "staged_gait_left_rad": None,
                    "reactionless_reach_ratio": None,
                    "plan_law": None, "planned_base_turn_rad": None,
                    "tracking_feedback": None,
                    "wall_time_s": time.perf_counter() - started, "message": _one_line(exc)})
        return row
    violated = m.get("joint_limits_violated")
    if violated is None:
        violated = joint_limits_violated(a, result.q)
    row.update({"status": m["status"], "captured": bool(m.get("captured", False)),
                "capture_time_s": m.get("capture_time_s"),
                "base_attitude_change_rad": m["base_attitude_change_rad"],
                "joint_limits_violated": bool(violated),
                "max_abs_torque_nm": m["max_abs_torque_nm"],
                "final_position_error_m": m.get("final_position_error_m"),
                "path_found": m.get("path_found"), "planned_miss_m": m.get("planned_miss_m"),
                "plan_law": m.get("plan_law"),
                "planned_base_turn_rad": m.get("planned_base_turn_rad"),
                "tracking_feedback": m.get("tracking_feedback"),
                "approach_time_s": m.get("approach_time_s"),
                "follow_up_time_s": m.get("follow_up_time_s"), "replans": m.get("replans"),
                "search_evaluations": m.get("search_evaluations"),
                "continuation_evaluations": m.get("continuation_evaluations"),
                "gait_knots_estimate": m.get("gait_knots_estimate"),
                "staged_gait_left_rad": m.get("staged_gait_left_rad"),
                "reactionless_reach_ratio": m.get("reactionless_reach_ratio"),
                "wall_time_s": m.get("wall_time_s", time.perf_counter() - started),
                "message": (m.get("message") or "").splitlines()[0] if m.get("message") else ""})
    return row


# ---------------------------------------------------------------------- summary
def _median(values) -> float | None:
    return float(np.median(values)) if len(values) else None


def _cost_goal(arm_name: str, n: int) -> float | None:
    goals = GOALS["median_wall_time_s"]
    if arm_name in goals:
        return goals[arm_name]
    return goals["7-joint"] if n == 7 else None


def compare(rows: list[dict], strategy: str, *, arm_name: str, n: int) -> dict:
    """Strategy ``strategy`` against gjm on one arm's rows: the figures and the goals."""
    by = {(r["case_id"], r["strategy"]): r for r in rows}
    ids = sorted({r["case_id"] for r in rows})
    gjm = [i for i in ids if (i, BASELINE) in by and by[i, BASELINE]["captured"]]
    mine = [by[i, strategy] for i in ids if (i, strategy) in by]
    ok = [i for i in gjm if (i, strategy) in by and by[i, strategy]["captured"]
          and not by[i, strategy]["joint_limits_violated"]]
    # gjm does not know the limits: its captures that stay within them, a real arm's
    feasible = [i for i in gjm if not by[i, BASELINE]["joint_limits_violated"]]
    ratios = []
    for i in ids:
        g, s = by.get((i, BASELINE)), by.get((i, strategy))
        if g and s and g["captured"] and s["captured"]:
            ratios.append(g["base_attitude_change_rad"]
                          / max(s["base_attitude_change_rad"], np.finfo(float).tiny))
    walls = [r["wall_time_s"] for r in mine if r["status"] != "error"]
    out = {"gjm_captures": len(gjm),
           "captures_of_gjm": len(ok),
           "captures_of_gjm_pct": 100.0 * len(ok) / len(gjm) if gjm else None,
           "gjm_captures_within_limits": len(feasible),
           "captures_of_gjm_within_limits": len(set(ok) & set(feasible)),
           "both_captured": len(ratios),
           "attitude_ratio_median": _median(ratios),
           "attitude_ratio_worst": float(min(ratios)) if ratios else None}
    goal_cost = _cost_goal(arm_name, n)
    out["goals"] = {
        "captures_of_gjm": (None if out["captures_of_gjm_pct"] is None
                            else out["captures_of_gjm_pct"] >= GOALS["captures_of_gjm_pct"]),
        "attitude_ratio_median": (None if not ratios
                                  else out["attitude_ratio_median"] >= GOALS["attitude_ratio"]),
        "attitude_ratio_worst": (None if not ratios
                                 else out["attitude_ratio_worst"] >= GOALS["attitude_ratio"]),
        "median_wall_time": (None if goal_cost is None or not walls
                             else _median(walls) < goal_cost),
    }
    out["median_wall_time_goal_s"] = goal_cost
    return out


def summarise(rows: list[dict], strategies: list[str]) -> dict:
    """Per arm and strategy: counts, and for S != gjm the comparison (:func:`compare`)."""
    arms_out = {}
    for arm_name in sorted({r["arm"] for r in rows}):
        mine = [r for r in rows if r["arm"] == arm_name]
        n = arm(arm_name).n
        entry = {"n": n, "cases": len({r["case_id"] for r in mine}), "strategies": {}}
        for s in strategies:
            srows = [r for r in mine if r["strategy"] == s]
            stats = {"runs": len(srows), "captured": sum(bool(r["captured"]) for r in srows),
                     "captured_within_limits": sum(bool(r["captured"])
                                                   and not r["joint_limits_violated"]
                                                   for r in srows),
                     "errors": sum(r["status"] == "error" for r in srows),
                     "statuses": {st: sum(r["status"] == st for r in srows)
                                  for st in sorted({r["status"] for r in srows})}}
            walls = [r["wall_time_s"] for r in srows if r["status"] != "error"]
            stats["wall_time_median_s"] = _median(walls)
            stats["wall_time_max_s"] = float(max(walls)) if walls else None
            if s != BASELINE and BASELINE in strategies:
                stats.update(compare(mine, s, arm_name=arm_name, n=n))
            entry["strategies"][s] = stats
        arms_out[arm_name] = entry
    return arms_out


def _fmt(value, spec: str = ".3g") -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    return format(value, spec)


def markdown(summary: dict) -> str:
    """``summary.md``: one table row per arm and strategy."""
    head = ("| arm | strategy | runs | captured (in limits) | errors | of gjm's captures | "
            "of those in limits | attitude gjm/S median | worst | wall median [s] | max [s] "
            "| goals met |")
    lines = [f"# Capture sets: seed {summary['settings']['seed']}, "
             f"{summary['settings']['count']} cases per arm", "",
             f"reactionless {summary['version']}, commit {summary['git_commit']}; "
             f"strategies {', '.join(summary['settings']['strategies'])}"
             + (f" (skipped: {', '.join(summary['skipped'])})" if summary["skipped"] else ""),
             "", head, "|" + "---|" * 12]
    for arm_name, entry in summary["arms"].items():
        for s, st in entry["strategies"].items():
            pct = feasible = "-"
            if st.get("captures_of_gjm_pct") is not None:
                pct = (f"{st['captures_of_gjm']}/{st['gjm_captures']} "
                       f"({st['captures_of_gjm_pct']:.0f} %)")
            if st.get("gjm_captures_within_limits"):
                feasible = (f"{st['captures_of_gjm_within_limits']}/"
                            f"{st['gjm_captures_within_limits']}")
            goals = st.get("goals")
            met = "-" if not goals else ", ".join(
                f"{k}: {_fmt(v)}" for k, v in goals.items() if v is not None) or "-"
            lines.append(
                f"| {arm_name} | {s} | {st['runs']} | {st['captured']} "
                f"({st['captured_within_limits']}) | {st['errors']} | {pct} | {feasible} | "
                f"{_fmt(st.get('attitude_ratio_median'))} | "
                f"{_fmt(st.get('attitude_ratio_worst'))} | "
                f"{_fmt(st.get('wall_time_median_s'), '.2f')} | "
                f"{_fmt(st.get('wall_time_max_s'), '.2f')} | {met} |")
    return "\n".join(lines) + "\n"


def git_commit() -> str:
    """The repository's commit (``+dirty`` with uncommitted changes), or ``unknown``."""
    root = Path(__file__).resolve().parents[1]
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                              text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=root, capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+dirty" if dirty.strip() else "")


# ---------------------------------------------------------------------- runner
def _param(text: str) -> tuple[str, str, object]:
    """``STRATEGY.KEY=VALUE`` (the value in TOML): ``(strategy, key, value)``."""
    name, sep, value = text.partition("=")
    kind, dot, key = name.strip().partition(".")
    if not (sep and dot and kind and key):
        raise argparse.ArgumentTypeError(f"{text!r}: expected STRATEGY.KEY=VALUE")
    try:
        parsed = tomllib.loads(f"v = {value.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value.strip()  # a bare word: a string
    return kind, key.strip(), parsed


def run_sets(arm_names, strategies, *, count: int, seed: int, workers: int,
             progress: bool = True, partial_csv: Path | None = None,
             distance: tuple[float, float] | None = None,
             around: tuple[float, float] | None = None,
             scheduler: str | None = None,
             at_limits: bool = False,
             params: dict[str, dict] | None = None) -> tuple[list[dict], list[str]]:
    """Every (case, strategy) of the arms on ``workers`` processes; (rows, skipped kinds).

    ``distance``: the near targets' band, m; ``around``: the band about the documented
    target, m (:func:`cases`). ``scheduler``: a Dask cluster instead of the process pool
    (``"local"``: a ``LocalCluster`` of ``workers`` processes; ``tcp://HOST:PORT``: a
    running scheduler, one task per thread of its workers).

    With ``partial_csv``, each row is appended to that CSV file as its run finishes (so a
    long set stopped part-way keeps what it ran). ``params``: per strategy, parameters
    that replace its defaults (``{"capture": {"staged_gait_budget": 9000000}}``).
    """
    skipped = [s for s in strategies if s not in STRATEGIES]
    for s in skipped:
        print(f"strategy '{s}' is not registered in this tree: skipped", file=sys.stderr)
    kinds = [s for s in strategies if s in STRATEGIES]
    tasks = [(c, s) for name in arm_names
             for c in cases(name, seed=seed, count=count, distance=distance, around=around,
                            at_limits=at_limits)
             for s in kinds]
    rows = []
    from tqdm import tqdm

    queue = TaskQueue()
    for task in tasks:  # in order: rank and cost alike
        queue.add((task, partial(run_case, *task, (params or {}).get(task[1]))), rank=0,
                  cost=0.0)
    sink = writer = None
    if partial_csv is not None:
        partial_csv.parent.mkdir(parents=True, exist_ok=True)
        sink = open(partial_csv, "w", newline="")
        writer = csv.DictWriter(sink, fieldnames=COLUMNS)
        writer.writeheader()
        sink.flush()
    bar = tqdm(total=len(tasks), disable=not progress, desc="capture sets", unit="run")

    def finished(task, future) -> None:
        rows.append(future.result())
        bar.update()
        if writer is not None:
            writer.writerow(_csv_row(rows[-1]))
            sink.flush()

    # one task per free worker (the rows of a run on one worker are written as they end)
    with _pool(scheduler, min(workers, max(len(tasks), 1))) as (pool, slots):
        drain(pool, slots, queue, finished)
    bar.close()
    if sink is not None:
        sink.close()
    rows.sort(key=lambda r: (r["arm"], r["case_id"], r["strategy"]))
    return rows, skipped


@contextmanager
def _pool(scheduler: str | None, workers: int):
    """``(executor, slots)``: the process pool of ``workers``, or a Dask cluster's.

    On a cluster this file and ``arms.py`` are uploaded to every worker first (the tasks
    and the arms they build are defined here).
    """
    if scheduler is None:
        with executor(workers) as pool:
            yield pool, workers
        return
    with dask_cluster(scheduler, workers if scheduler == "local" else None) as pool:
        here = Path(__file__).resolve().parent
        for name in ("arms.py", "capture_sets.py"):
            pool.client.upload_file(str(here / name), load=False)
        yield pool, pool.threads()


def _csv_row(row: dict) -> dict:
    return {k: ("" if row.get(k) is None else row.get(k)) for k in COLUMNS}


def _typed(row: dict) -> dict:
    """A row read back from ``cases.csv``: its columns as :func:`run_case` gives them."""
    out = dict(row)
    for key in set(row) & set(_BOOL_COLUMNS + _INT_COLUMNS + _FLOAT_COLUMNS):
        value = row[key]
        if value == "":
            out[key] = None
        elif key in _BOOL_COLUMNS:
            if value not in ("True", "False"):
                raise ValueError(f"column {key!r}: {value!r} is not True or False")
            out[key] = value == "True"
        else:
            out[key] = (int if key in _INT_COLUMNS else float)(value)
    return out


def reused_rows(directory: Path, case_list: list[Case], run: list[str]) -> list[dict]:
    """Rows of an earlier run (``directory/cases.csv``) for these cases, other strategies.

    Only rows of strategies not in ``run`` and of cases in ``case_list`` are kept (a set
    re-run for one strategy is compared with another's earlier runs of the same cases); a
    kept row whose start or target differs from its case's is an error (another set under
    the same case id), as is a missing or malformed file (ValueError, one line). Each kept
    row's ``reused_from`` names the file.
    """
    path = Path(directory) / "cases.csv"
    if not path.is_file():
        raise ValueError(f"--reuse: no cases.csv in {directory}")
    by_id = {c.case_id: c for c in case_list}
    kept = []
    with open(path, newline="") as fh:
        for line, row in enumerate(csv.DictReader(fh), start=2):
            missing = [k for k in ("case_id", "strategy", "start_q", "target", "captured")
                       if k not in row]
            if missing:
                raise ValueError(f"--reuse: {path} has no column {missing[0]!r}")
            case = by_id.get(row["case_id"])
            if case is None or row["strategy"] in run:
                continue
            for key, value in (("start_q", case.start_q), ("target", case.target)):
                if not np.allclose(json.loads(row[key]), value, atol=1e-6):
                    raise ValueError(f"--reuse: {path} line {line}: case {case.case_id}'s "
                                     f"{key} differs from this set's (another set?)")
            try:
                typed = _typed(row)
            except ValueError as exc:
                raise ValueError(f"--reuse: {path} line {line}: {exc}") from None
            typed["reused_from"] = str(path)
            kept.append(typed)
    return kept


def write_outputs(out: Path, rows: list[dict], summary: dict, case_list: list[Case]) -> None:
    """``cases.csv``, ``summary.json``, ``summary.md`` into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "cases.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS)
        writer.writeheader()
        for r in rows:
            writer.writerow(_csv_row(r))
    summary = {**summary, "cases": [asdict(c) for c in case_list]}
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    (out / "summary.md").write_text(markdown(summary))


def _names(text: str) -> list[str]:
    return [x.strip() for x in text.split(",") if x.strip()]


def _band(text: str) -> tuple[float, float]:
    try:
        lo, hi = (float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LO,HI in metres, not {text!r}") from None
    return lo, hi


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arms", type=_names, default=list(DEFAULT_ARMS),
                        help="comma-separated arm names (benchmarks/arms.py)")
    parser.add_argument("--strategies", type=_names, default=list(DEFAULT_STRATEGIES))
    parser.add_argument("--count", type=int, default=12, help="cases per arm")
    parser.add_argument("--seed", type=int, default=0, help="root seed of the sets")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--scheduler", default=None, metavar="local|tcp://HOST:PORT",
                        help="run on a Dask cluster (a LocalCluster of --workers processes, "
                             "or a running scheduler) instead of a process pool")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--distance", type=_band, default=None, metavar="LO,HI",
                        help="near targets: goal configurations drawn around the start, "
                             "targets LO to HI m from the start end-effector")
    parser.add_argument("--around", type=_band, default=None, metavar="LO,HI",
                        help="targets LO to HI m around the arm's documented target, from "
                             "its documented start (paper-planar3, satellite-7dof, panda-bus)")
    parser.add_argument("--at-limits", action="store_true",
                        help="random starts with one or two joints on a limit or within "
                             f"{AT_LIMIT_INSET} rad of it (not with --around)")
    parser.add_argument("--param", type=_param, action="append", default=[],
                        metavar="STRATEGY.KEY=VALUE",
                        help="a strategy parameter instead of its default, the value in "
                             "TOML (e.g. capture.staged_gait_budget=9000000); repeatable")
    parser.add_argument("--reuse", type=Path, default=None, metavar="DIR",
                        help="an earlier run's output directory: its rows of the other "
                             "strategies for these cases join the tables (e.g. gjm's, "
                             "when only capture is run again)")
    args = parser.parse_args(argv)
    params: dict[str, dict] = {}
    for kind, key, value in args.param:
        params.setdefault(kind, {})[key] = value
    try:
        for kind, table in params.items():  # a misspelt key: one line before any run
            if kind in STRATEGIES:
                parse_params(kind, {"target": [0.0, 0.0], **table})
        case_list = [c for name in args.arms
                     for c in cases(name, seed=args.seed, count=args.count,
                                    distance=args.distance, around=args.around,
                                    at_limits=args.at_limits)]
        reused = ([] if args.reuse is None
                  else reused_rows(args.reuse, case_list, args.strategies))
    except Exception as exc:  # an unknown arm, a missing package, a bad --reuse: one line
        print(f"error: {_one_line(exc)}", file=sys.stderr)
        return 2
    started = time.perf_counter()
    try:
        rows, skipped = run_sets(args.arms, args.strategies, count=args.count,
                                 seed=args.seed, workers=args.workers,
                                 progress=not args.quiet,
                                 partial_csv=args.out / "cases.partial.csv",
                                 distance=args.distance, around=args.around,
                                 scheduler=args.scheduler, at_limits=args.at_limits,
                                 params=params)
    except ReactionlessError as exc:  # a cluster that cannot be reached: nothing written
        (args.out / "cases.partial.csv").unlink(missing_ok=True)
        print(f"error: {_one_line(exc)}", file=sys.stderr)
        return 2
    kinds = [s for s in args.strategies if s not in skipped]
    kinds += sorted({r["strategy"] for r in reused} - set(kinds))
    rows = sorted(rows + reused, key=lambda r: (r["arm"], r["case_id"], r["strategy"]))
    summary = {"version": __version__, "git_commit": git_commit(), "versions": provenance(),
               "settings": {"arms": args.arms, "strategies": kinds, "count": args.count,
                            "seed": args.seed, "workers": args.workers,
                            "scheduler": args.scheduler,
                            "min_distance_m": MIN_DISTANCE, "limit_margin": LIMIT_MARGIN,
                            "distance_band_m": (None if args.distance is None
                                                else list(args.distance)),
                            "near_spread": list(NEAR_SPREAD),
                            "around_band_m": (None if args.around is None
                                              else list(args.around)),
                            "at_limits": args.at_limits, "at_limit_inset_rad": AT_LIMIT_INSET,
                            "bus_clearance_m": BUS_CLEARANCE, "min_sigma_m": MIN_SIGMA,
                            "run_settings": ("strategy defaults but for params, the model's "
                                             "default gains"),
                            "params": params,
                            "reused_from": None if args.reuse is None else str(args.reuse)},
               "skipped": skipped, "goals": GOALS,
               "wall_time_s": time.perf_counter() - started,
               "arms": summarise(rows, kinds)}
    write_outputs(args.out, rows, summary, case_list)
    (args.out / "cases.partial.csv").unlink(missing_ok=True)
    print((args.out / "summary.md").read_text())
    print(f"outputs in {args.out} ({summary['wall_time_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
