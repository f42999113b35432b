"""benchmarks/arms.py and benchmarks/capture_sets.py: the arms, the seeded cases, one row.

The targets are checked with Pinocchio directly (base placed so that the system CoM is where
it starts, attitude unchanged), not with the ZeroMomentumKinematics the generator uses.
"""

import argparse
import sys
from importlib import metadata
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"
sys.path.insert(0, str(BENCH))
try:
    import arms
    import capture_sets as cs
finally:
    sys.path.remove(str(BENCH))

try:
    metadata.distribution("example-robot-data")
    HAVE_ERD = True
except metadata.PackageNotFoundError:
    HAVE_ERD = False

ARMS = ["paper-planar3", "satellite-7dof", "anthro6-850kg", "random5-s3", "random7-s4",
        "planar4-s2"]


def _placed(model, q, base_quat, com0):
    """Pinocchio configuration with joints q, base attitude base_quat, system CoM at com0."""
    pm, data = model.pin_model, model.create_data()
    qp = pin.neutral(pm)
    qp[model.nq_base:] = q
    if model.kind == "planar":
        qp[2] = 2 * np.arctan2(base_quat[2], base_quat[3])
    else:
        qp[3:7] = base_quat
    com = pin.centerOfMass(pm, data, qp)
    rows = 2 if model.kind == "planar" else 3
    qp[:rows] += (com0 - com)[:rows]
    return qp


def _ee(model, qp):
    data = model.create_data()
    pin.framesForwardKinematics(model.pin_model, data, qp)
    return data.oMf[model.ee_frame_id].translation.copy(), data.oMi[1]


def test_cases_are_a_pure_function_of_arm_seed_and_count():
    a = cs.cases("paper-planar3", seed=11, count=5)
    assert a == cs.cases("paper-planar3", seed=11, count=5)
    assert cs.cases("paper-planar3", seed=11, count=3) == a[:3]
    other = cs.cases("paper-planar3", seed=12, count=5)
    assert all(x.target != y.target for x, y in zip(a, other, strict=True))
    assert len({c.case_id for c in a}) == 5
    kinds = [c.start_kind for c in a]
    assert kinds == ["documented", "random", "random", "documented", "random"]
    assert a[0].start_q == tuple(arms.arm("paper-planar3").starts[0])


@pytest.mark.parametrize("name", ARMS)
def test_targets_are_reachable_well_posed_and_far_enough(name):
    arm = arms.arm(name)
    model = arm.model
    for case in cs.cases(name, seed=5, count=4):
        lo, hi = arm.limits[:, 0], arm.limits[:, 1]
        for q in (np.array(case.start_q), np.array(case.goal_q)):
            assert np.all(q > lo) and np.all(q < hi)
        start = model.state(case.start_q)
        qp0, _ = model.to_pinocchio(start)
        com0 = pin.centerOfMass(model.pin_model, model.create_data(), qp0)
        ee0, _ = _ee(model, qp0)
        # the configuration it was drawn from puts the end-effector on the target with the
        # CoM fixed and the base attitude unchanged
        qp = _placed(model, np.array(case.goal_q), start.base_quaternion, com0)
        ee, base = _ee(model, qp)
        np.testing.assert_allclose(ee, case.target, atol=1e-9)
        np.testing.assert_allclose(base.rotation, np.eye(3), atol=1e-12)
        distance = np.linalg.norm(ee - ee0)
        assert distance >= cs.MIN_DISTANCE
        assert distance == pytest.approx(case.distance_m, abs=1e-9)
        local = base.rotation.T @ (ee - base.translation)
        assert np.any(np.abs(local) > arm.bus_half_extents + cs.BUS_CLEARANCE)
        if model.kind == "planar":
            assert case.target[2] == 0.0


@pytest.mark.parametrize("name", ["paper-planar3", "satellite-7dof", "anthro6-850kg"])
def test_near_targets_lie_in_their_band_and_leave_the_far_sets_alone(name):
    band = (0.1, 0.4)
    arm = arms.arm(name)
    model = arm.model
    near = cs.cases(name, seed=5, count=4, distance=band)
    assert near == cs.cases(name, seed=5, count=4, distance=band)
    assert cs.cases(name, seed=5, count=2, distance=band) == near[:2]
    assert [c.case_id for c in near] == [f"{name}-s5-d0.1-0.4-{i:03d}" for i in range(4)]
    far = cs.cases(name, seed=5, count=4)
    assert [c.case_id for c in far] == [f"{name}-s5-{i:03d}" for i in range(4)]
    for case, other in zip(near, far, strict=True):
        assert band[0] <= case.distance_m <= band[1]
        assert case.start_q == other.start_q or case.start_kind == "random"
        start = model.state(case.start_q)
        qp0, _ = model.to_pinocchio(start)
        com0 = pin.centerOfMass(model.pin_model, model.create_data(), qp0)
        ee0, _ = _ee(model, qp0)
        qp = _placed(model, np.array(case.goal_q), start.base_quaternion, com0)
        ee, _ = _ee(model, qp)
        np.testing.assert_allclose(ee, case.target, atol=1e-9)
        assert np.linalg.norm(ee - ee0) == pytest.approx(case.distance_m, abs=1e-9)
    from reactionless.errors import ScenarioError

    with pytest.raises(ScenarioError, match="distance band"):
        cs.cases(name, seed=5, count=1, distance=(0.4, 0.1))


@pytest.mark.parametrize("distance", [None, (0.1, 0.4)])
def test_starts_at_the_limits_put_one_or_two_joints_on_or_near_a_limit(distance):
    name = "random6-s1"
    lower, upper = arms.arm(name).model.joint_limits
    at = cs.cases(name, seed=5, count=6, distance=distance, at_limits=True)
    assert at == cs.cases(name, seed=5, count=6, distance=distance, at_limits=True)
    plain = cs.cases(name, seed=5, count=6, distance=distance)
    for case, other in zip(at, plain, strict=True):
        assert case.case_id.startswith(f"{name}-s5-L-")
        if case.index % cs.DOCUMENTED_EVERY == 0:
            assert case.start_kind == "documented" and case.start_q == other.start_q
            continue
        assert case.start_kind == "at-limit"
        q = np.array(case.start_q)
        inside = np.minimum(q - lower, upper - q)
        assert (inside >= 0.0).all()
        assert 1 <= np.count_nonzero(inside <= cs.AT_LIMIT_INSET) <= 2
    from reactionless.errors import ScenarioError

    with pytest.raises(ScenarioError, match="not with at_limits"):
        cs.cases("paper-planar3", seed=5, count=1, around=(0.1, 0.2), at_limits=True)


def _bodies(model):
    return list(model.pin_model.inertias)[1:]


@pytest.mark.parametrize("name", ["paper-planar3", "satellite-7dof"])
def test_targets_around_the_documented_one_lie_in_their_band(name):
    """The issue's sets: the documented start, the documented target moved LO-HI m."""
    band = (0.1, 0.4)
    arm = arms.arm(name)
    around = cs.cases(name, seed=3, count=6, around=band)
    assert around == cs.cases(name, seed=3, count=6, around=band)
    assert cs.cases(name, seed=3, count=2, around=band) == around[:2]
    assert [c.case_id for c in around] == [f"{name}-s3-a0.1-0.4-{i:03d}" for i in range(6)]
    from reactionless.experiments import PAPER_SETUPS

    setup = PAPER_SETUPS[name]
    qp0, _ = arm.model.to_pinocchio(arm.model.state(setup.start))
    ee0, _ = _ee(arm.model, qp0)
    offsets = []
    for case in around:
        assert case.start_q == tuple(setup.start) and case.goal_q == ()
        target = np.array(case.target)
        offsets.append(target[:len(setup.target)] - np.array(setup.target))
        assert band[0] <= np.linalg.norm(offsets[-1]) <= band[1]
        assert np.linalg.norm(target - ee0) == pytest.approx(case.distance_m, abs=1e-9)
        if arm.model.kind == "planar":
            assert target[2] == 0.0
    assert np.linalg.matrix_rank(np.array(offsets), tol=1e-3) == len(setup.target)
    from reactionless.errors import ScenarioError

    with pytest.raises(ScenarioError, match="no documented target"):
        cs.cases("random6-s1", seed=3, count=1, around=band)
    with pytest.raises(ScenarioError, match="two kinds of set"):
        cs.cases(name, seed=3, count=1, around=band, distance=band)
    with pytest.raises(ScenarioError, match="around band"):
        cs.cases(name, seed=3, count=1, around=(0.4, 0.1))


@pytest.mark.parametrize("make,n", [(arms.random_arm, 5), (arms.random_arm, 6),
                                    (arms.random_arm, 7), (arms.random_planar_arm, 3),
                                    (arms.random_planar_arm, 4)])
def test_random_arms_are_valid_models_and_differ_by_seed(make, n):
    a, b = make(0, n), make(1, n)
    assert make(0, n).model.urdf == a.model.urdf  # seeded
    assert a.model.urdf != b.model.urdf
    for arm in (a, b):
        model, pm = arm.model, arm.model.pin_model
        assert model.n == n
        bodies = _bodies(model)
        assert 100.0 <= bodies[0].mass <= 2000.0
        for body in bodies:
            assert body.mass > 0
            moments = np.linalg.eigvalsh(body.inertia)
            assert moments.min() > 0
            for i in range(3):  # triangle inequality of the principal moments
                assert moments[i] <= moments[(i + 1) % 3] + moments[(i + 2) % 3] + 1e-12
        assert np.all(arm.limits[:, 0] < arm.limits[:, 1])
        assert np.all(np.abs(arm.limits) < 3.2)
        assert np.all(pm.effortLimit[model.nb:] > 0) and np.all(pm.velocityLimit[model.nb:] > 0)
        # links 0.2-1.0 m between consecutive joints
        lengths = [np.linalg.norm(pm.jointPlacements[j].translation)
                   for j in range(3, pm.njoints)]
        assert all(0.2 - 1e-9 <= x <= 1.0 + 1e-9 for x in lengths)
        # a usable arm: the generalized Jacobian's position rows have full rank at a start
        case = cs.cases(arm, seed=0, count=1)[0]
        assert case.distance_m >= cs.MIN_DISTANCE
    masses_a = [x.mass for x in _bodies(a.model)]
    masses_b = [x.mass for x in _bodies(b.model)]
    assert masses_a != masses_b


def test_anthropomorphic_arm_on_its_850_kg_bus():
    arm = arms.arm("anthro6-850kg")
    model, pm = arm.model, arm.model.pin_model
    assert (model.kind, model.n) == ("spatial", 6)
    assert _bodies(model)[0].mass == pytest.approx(850.0)  # bus and both panels
    axes = []
    for j in range(2, pm.njoints):
        axis = pm.joints[j].shortname()
        axes.append(axis[-1].lower())
    assert axes == ["z", "y", "y", "z", "y", "z"]  # yaw, pitch, pitch, roll, pitch, roll
    assert np.all(pm.effortLimit[model.nb:] > 0) and np.all(pm.velocityLimit[model.nb:] > 0)
    assert np.all(arm.limits[:, 0] < arm.limits[:, 1]) and np.all(np.abs(arm.limits) < 3.2)


@pytest.mark.skipif(not HAVE_ERD, reason="example-robot-data (the Panda's URDF) not installed")
def test_panda_is_mounted_as_the_example_mounts_it():
    arm = arms.arm("panda-bus")
    assert (arm.model.n, arm.model.base_link, arm.model.ee_frame) == (7, "bus", "panda_hand_tcp")
    assert np.all(arm.limits[:, 1] - arm.limits[:, 0] < 2 * np.pi)
    assert np.all((arm.starts[0] > arm.limits[:, 0]) & (arm.starts[0] < arm.limits[:, 1]))


def test_unknown_arm_and_bad_sizes_are_typed_errors():
    from reactionless.errors import ModelError, ScenarioError

    with pytest.raises(ModelError, match="unknown arm"):
        arms.arm("no-such-arm")
    with pytest.raises(ModelError, match="5..7"):
        arms.random_arm(0, 4)
    with pytest.raises(ScenarioError, match="count"):
        cs.cases("paper-planar3", seed=0, count=-1)


def test_joint_limit_check():
    arm = arms.arm("planar4-s2")
    q = np.tile(arm.limits.mean(axis=1), (3, 1))
    assert not cs.joint_limits_violated(arm, q)
    q[1, 2] = arm.limits[2, 1] + 1e-6
    assert cs.joint_limits_violated(arm, q)


def test_one_gjm_run_gives_a_complete_row():
    case = min(cs.cases("paper-planar3", seed=0, count=6), key=lambda c: c.distance_m)
    row = cs.run_case(case, "gjm", {"duration": 5.0})  # a shorter quintic: a faster test
    assert set(cs.COLUMNS) <= set(row)
    assert row["status"] != "error", row["message"]
    assert isinstance(row["captured"], bool) and isinstance(row["joint_limits_violated"], bool)
    if row["captured"]:
        assert 0 < row["capture_time_s"] <= 10.0
        assert row["final_position_error_m"] < 0.05
    assert row["base_attitude_change_rad"] > 0  # gjm is not reactionless
    assert row["max_abs_torque_nm"] > 0 and row["wall_time_s"] > 0
    bad = cs.run_case(case, "no-such-strategy")
    assert bad["status"] == "error" and "no-such-strategy" in bad["message"]
    assert "\n" not in bad["message"]


def test_unregistered_strategy_is_skipped(capsys):
    rows, skipped = cs.run_sets(["paper-planar3"], ["no-such-strategy"], count=1, seed=0,
                                workers=1, progress=False)
    assert rows == [] and skipped == ["no-such-strategy"]
    assert "no-such-strategy" in capsys.readouterr().err


def test_rows_reach_the_partial_file_as_each_run_ends_on_one_worker(tmp_path, monkeypatch):
    partial = tmp_path / "cases.partial.csv"
    seen = []

    def fake(case, strategy, params=None):  # what the partial file holds when each run starts
        seen.append(len(partial.read_text().splitlines()))
        return {"arm": case.arm, "case_id": case.case_id, "strategy": strategy,
                "status": "timeout", "captured": False}

    monkeypatch.setattr(cs, "run_case", fake)
    rows, _ = cs.run_sets(["paper-planar3"], ["gjm", "capture"], count=2, seed=0, workers=1,
                          progress=False, partial_csv=partial)
    assert seen == [1, 2, 3, 4]  # the header, then one row per run already ended
    assert len(rows) == 4 and len(partial.read_text().splitlines()) == 5


def test_param_sets_one_strategys_parameters_and_a_bad_one_is_one_line(monkeypatch, capsys,
                                                                       tmp_path):
    assert cs._param("capture.staged_gait_budget=9000000") == (
        "capture", "staged_gait_budget", 9000000)
    assert cs._param("gjm.duration = 5.5") == ("gjm", "duration", 5.5)
    assert cs._param("capture.target_velocity=[0.0, 0.01]")[2] == [0.0, 0.01]
    with pytest.raises(argparse.ArgumentTypeError, match="STRATEGY.KEY=VALUE"):
        cs._param("staged_gait_budget=9")
    seen = []

    def fake(case, strategy, params=None):
        seen.append((strategy, params))
        return {"arm": case.arm, "case_id": case.case_id, "strategy": strategy,
                "status": "timeout", "captured": False}

    monkeypatch.setattr(cs, "run_case", fake)
    cs.run_sets(["paper-planar3"], ["gjm", "capture"], count=1, seed=0, workers=1,
                progress=False, params={"capture": {"knots": 24}})
    assert sorted(seen, key=str) == [("capture", {"knots": 24}), ("gjm", None)]
    out = tmp_path / "out"
    code = cs.main(["--arms", "paper-planar3", "--strategies", "capture", "--count", "1",
                    "--workers", "1", "--quiet", "--param", "capture.knotz=24",
                    "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "knotz" in err and not out.exists()


def test_a_set_on_a_dask_cluster_gives_the_process_pools_rows():
    """``--scheduler local``: the same tasks on a Dask LocalCluster of two processes (this
    file's modules uploaded to its workers) give the pool's rows but for the wall times."""
    args = dict(count=1, seed=3, workers=2, progress=False)
    pooled, _ = cs.run_sets(["paper-planar3"], ["gjm", "capture"], **args)
    clustered, _ = cs.run_sets(["paper-planar3"], ["gjm", "capture"], scheduler="local",
                               **args)
    assert [r["status"] for r in clustered] == ["captured", "captured"]
    for a, b in zip(pooled, clustered, strict=True):
        assert {k: v for k, v in a.items() if k != "wall_time_s"} == {
            k: v for k, v in b.items() if k != "wall_time_s"}


def test_a_cluster_that_cannot_be_reached_is_one_line_and_nothing_written(tmp_path, capsys):
    out = tmp_path / "out"
    assert cs.main(["--arms", "paper-planar3", "--strategies", "gjm", "--count", "1",
                    "--quiet", "--scheduler", "tcp://127.0.0.1:9", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "cannot connect" in err
    assert not out.exists() or not any(out.iterdir())


def _row(case_id, strategy, captured, attitude, wall=1.0, violated=False):
    return {"arm": "paper-planar3", "case_id": case_id, "strategy": strategy,
            "status": "captured" if captured else "timeout", "captured": captured,
            "base_attitude_change_rad": attitude, "joint_limits_violated": violated,
            "wall_time_s": wall}


def test_summary_compares_against_gjm_on_the_same_cases():
    rows = [_row("a", "gjm", True, 0.1), _row("a", "x", True, 1e-4, wall=2.0),
            _row("b", "gjm", True, 0.2), _row("b", "x", True, 1e-2, wall=6.0, violated=True),
            _row("c", "gjm", False, 0.3), _row("c", "x", True, 1e-5, wall=4.0),
            _row("d", "gjm", True, 0.2, violated=True), _row("d", "x", False, 1e-18, wall=4.0)]
    out = cs.summarise(rows, ["gjm", "x"])["paper-planar3"]["strategies"]
    x = out["x"]
    assert (out["gjm"]["captured"], x["captured"], x["captured_within_limits"]) == (3, 3, 2)
    assert x["captures_of_gjm"] == 1 and x["captures_of_gjm_pct"] == pytest.approx(100 / 3)
    # gjm's captures within the joint limits (a and b), and the strategy's among them (a)
    assert (x["gjm_captures_within_limits"], x["captures_of_gjm_within_limits"]) == (2, 1)
    assert "| 1/3 (33 %) | 1/2 |" in cs.markdown({
        "settings": {"seed": 0, "count": 4, "strategies": ["gjm", "x"]}, "version": "v",
        "git_commit": "c", "skipped": [],
        "arms": {"paper-planar3": {"strategies": {"x": x}}}})
    ratios = [0.1 / 1e-4, 0.2 / 1e-2]  # the cases both captured
    assert x["attitude_ratio_median"] == pytest.approx(np.median(ratios))
    assert x["attitude_ratio_worst"] == pytest.approx(min(ratios))
    assert x["wall_time_median_s"] == pytest.approx(4.0)
    assert x["goals"] == {"captures_of_gjm": False, "attitude_ratio_median": True,
                          "attitude_ratio_worst": False, "median_wall_time": True}


def test_an_earlier_runs_rows_are_reused_for_the_other_strategies(tmp_path, capsys):
    """``--reuse DIR``: DIR's rows of strategies not run, for this set's cases, join the
    tables (typed as a run gives them, ``reused_from`` set); a row of another set under
    the same case id, or no cases.csv, is one error line and exit 2, nothing written."""
    import csv
    import json

    case = cs.cases("paper-planar3", seed=0, count=1)[0]
    row = {"arm": case.arm, "case_id": case.case_id, "seed": case.seed,
           "start_q": json.dumps(list(case.start_q)), "target": json.dumps(list(case.target)),
           "strategy": "gjm", "status": "captured", "captured": True, "capture_time_s": 9.5,
           "base_attitude_change_rad": 0.12, "joint_limits_violated": False,
           "wall_time_s": 0.3, "replans": None, "message": ""}
    earlier = tmp_path / "earlier"
    earlier.mkdir()

    def write(rows):
        with open(earlier / "cases.csv", "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=cs.COLUMNS)
            writer.writeheader()
            for r in rows:
                writer.writerow(cs._csv_row(r))

    other = dict(row, case_id="paper-planar3-s0-999")  # not in this set: left out
    write([row, other, dict(row, strategy="no-such-strategy")])  # that one is run here
    out = tmp_path / "out"
    args = ["--arms", "paper-planar3", "--count", "1", "--seed", "0", "--strategies",
            "no-such-strategy", "--quiet", "--out", str(out), "--reuse", str(earlier)]
    assert cs.main(args) == 0
    back = list(csv.DictReader(open(out / "cases.csv")))
    assert [(r["case_id"], r["strategy"]) for r in back] == [(case.case_id, "gjm")]
    assert back[0]["reused_from"] == str(earlier / "cases.csv")
    summary = json.loads((out / "summary.json").read_text())
    gjm = summary["arms"]["paper-planar3"]["strategies"]["gjm"]
    assert gjm["captured"] == 1 and gjm["wall_time_median_s"] == pytest.approx(0.3)
    assert summary["settings"]["reused_from"] == str(earlier)
    typed = cs.reused_rows(earlier, [case], ["capture"])
    assert typed[0]["captured"] is True and typed[0]["replans"] is None
    assert typed[0]["base_attitude_change_rad"] == pytest.approx(0.12)
    capsys.readouterr()
    write([dict(row, target=json.dumps([t + 0.1 for t in case.target]))])
    bad = tmp_path / "bad"
    assert cs.main([*args[:-3], str(bad), "--reuse", str(earlier)]) == 2
    err = capsys.readouterr().err.strip()
    assert "differs" in err and "\n" not in err and not bad.exists()
    assert cs.main([*args[:-3], str(bad), "--reuse", str(tmp_path / "none")]) == 2
    assert "no cases.csv" in capsys.readouterr().err and not bad.exists()


def test_run_all_capture_target_skips_without_the_strategy_and_reports_with_it(monkeypatch):
    from reactionless.planning import STRATEGIES

    sys.path.insert(0, str(BENCH))
    try:
        import run_all
    finally:
        sys.path.remove(str(BENCH))
    monkeypatch.delitem(STRATEGIES, "capture", raising=False)
    skipped = run_all.capture_cost(1)
    assert "skipped" in skipped and "skipped" in run_all.capture_rows(skipped)[0][2]
    monkeypatch.setitem(STRATEGIES, "capture", STRATEGIES["gjm"])
    seen = []

    def fake_run(case, strategy):
        seen.append((case.arm, strategy))
        wall = 1.0 + len(seen)
        return {"status": "captured", "captured": True, "wall_time_s": wall, "message": ""}

    monkeypatch.setattr(cs, "run_case", fake_run)
    out = run_all.capture_cost(2)
    assert seen == [("paper-planar3", "capture")] * 2 + [("satellite-7dof", "capture")] * 2
    assert out["paper-planar3"]["median_s"] == pytest.approx(2.5)
    assert out["satellite-7dof"]["max_s"] == pytest.approx(5.0)
    rows = run_all.capture_rows(out)
    assert [row[-1] for row in rows] == ["yes", "yes"]


def test_mount_on_satellite_wraps_any_arm_and_rejects_bad_text():
    from reactionless import FloatingBaseModel
    from reactionless.errors import ModelError
    from reactionless.model.published import mount_on_satellite

    arm = ('<robot name="toy"><link name="root"/><link name="a"><inertial><mass value="2"/>'
           '<inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>'
           '<visual><geometry><box size="1 1 1"/></geometry></visual></link>'
           '<link name="finger"><inertial><mass value="0.1"/><inertia ixx="0.001" '
           'iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>'
           '<joint name="j1" type="revolute"><parent link="root"/><child link="a"/>'
           '<axis xyz="0 0 1"/><limit lower="-1" upper="2" effort="5" velocity="1"/>'
           '<dynamics damping="3"/></joint>'
           '<joint name="f" type="prismatic"><parent link="a"/><child link="finger"/>'
           '<axis xyz="1 0 0"/><limit lower="0" upper="0.04" effort="5" velocity="1"/></joint>'
           '<transmission name="t"/></robot>')
    text = mount_on_satellite(arm, root_link="root", mount_xyz=(0, 0, 0.5), bus_mass=300.0,
                              bus_edge=1.2)
    assert "<visual" not in text and "<dynamics" not in text and "transmission" not in text
    model = FloatingBaseModel.from_urdf(text, base_link="bus", end_effector="finger")
    assert model.n == 1  # the prismatic finger is frozen
    bus = model.pin_model.inertias[1]
    assert bus.mass == pytest.approx(300.0)
    np.testing.assert_allclose(np.diag(bus.inertia), 300.0 * 1.2**2 / 6)
    np.testing.assert_allclose(np.array(model.joint_limits).T, [[-1.0, 2.0]])
    for bad, match in (("<robot", "not valid XML"), ("<a/>", "not a URDF"), (arm, "no link")):
        with pytest.raises(ModelError, match=match):
            mount_on_satellite(bad, root_link="nowhere" if bad is arm else "root",
                               mount_xyz=(0, 0, 0), bus_mass=1.0, bus_edge=1.0)


def test_a_loop_gait_captures_where_the_transcription_stalls():
    """On the nearly integrable random planar arm, a seeded case whose goal configurations
    lie off the start's reactionless leaf: the transcription's start does not solve; the
    loop gait does, and its plan keeps the base attitude to round-off."""
    from reactionless.planning import parse_params
    from reactionless.planning.capture.plans import plan_capture
    from reactionless.planning.targets import FixedTarget

    arm = arms.arm("planar3-s1")
    case = cs.cases(arm, seed=0, count=3)[2]
    start, goal = arm.model.state(case.start_q), np.array(case.target)

    def plan(gaits, **more):
        params = parse_params("capture", {"target": list(case.target), "gaits": gaits, **more})
        return plan_capture(arm.model, start, FixedTarget(goal), params), params

    alone, _ = plan(0, continuation_budget=0)
    assert not alone.found and alone.miss_m > 0.1
    assert alone.gait_knots is None  # no gait ranked
    found, params = plan(3)
    assert found.found and found.starts_tried == params.restarts + 2
    # the cheapest gait's estimate is what the search ranked: within the cap, and of the
    # order of the steps the polished gait came out on
    assert found.gait_knots is not None and found.gait_knots <= 4096
    assert 0.25 < (len(found.knots) - 1) / found.gait_knots < 4
    assert found.miss_m < params.capture_tolerance / 10
    assert len(found.knots) - 1 > 48  # the loops: far more steps than the transcription's
    y = found.profile.y
    assert np.abs(y[:, 0] - y[0, 0]).max() < 1e-12
    lower, upper = arm.model.joint_limits
    assert np.all(found.profile.y[:, 1:] >= lower) and np.all(found.profile.y[:, 1:] <= upper)


def _case_path(name: str, seed: int, index: int):
    """Case ``index`` of seed ``seed`` on arm ``name`` as the capture search sets it up:
    (model, goal, params, kin, y0, lower, upper, path on ``params.knots`` steps)."""
    from reactionless.planning import parse_params
    from reactionless.planning.capture.params import PATH_CLEARANCE
    from reactionless.planning.capture.plans import joint_bounds
    from reactionless.planning.capture.transcription import Transcription
    from reactionless.planning.common import independent_rows
    from reactionless.planning.kinematics import ZeroMomentumKinematics

    arm = arms.arm(name)
    case = cs.cases(arm, seed=seed, count=index + 1)[index]
    model, goal = arm.model, np.array(case.target)
    params = parse_params("capture", {"target": list(case.target)})
    start = model.state(case.start_q)
    kin = ZeroMomentumKinematics(model, start)
    y0 = kin.initial_vector(start)
    lower, upper = joint_bounds(model, params.limit_margin)
    path = Transcription(kin, y0, independent_rows(model), lower + PATH_CLEARANCE,
                         upper - PATH_CLEARANCE, params.knots)
    return model, goal, params, kin, y0, lower, upper, path


def test_a_six_joint_law_past_its_stops_is_cleared_and_followed_up():
    """random6-s3 (seed 17, case 1), a 6-joint arm (``J_g P`` square, no self-motion): the
    path solved on 192 steps runs along a joint's limit, and its law drifts past the stop
    there (by about 0.05 rad) and ends centimetres off. Polished again that much farther
    from the stops, its law stays within them, reactionless; a search from that law's end
    is run, and the plan's miss is the closer of the law's and that search's."""
    from reactionless.planning.capture.laws import path_law, profile_followed
    from reactionless.planning.capture.search import _Search, follow_up_params, search_path
    from reactionless.planning.capture.transcription import Transcription, initial_paths

    model, goal, params, kin, y0, lower, upper, path = _case_path("random6-s3", 17, 1)
    search = _Search(path, goal, params)
    Q, miss, coupling = path.solve(goal, initial_paths(path, goal, search.rng, 0), tol=search.tol)
    fine = path.refined(192)
    Q, miss, coupling = fine.polish(goal, fine.resample(Q), tol=search.tol, iterations=400)
    assert miss < search.tol and coupling < 1e-10
    law = path_law(fine, Q)
    ref = law.profile(kin, y0, params.samples)
    assert not profile_followed(kin, ref, lower, upper)
    q = ref.y[:, kin.na:]
    assert 0.01 < np.max(np.maximum(lower - q, q - upper)) < 2 * params.limit_margin
    cleared, profile = search.cleared(law, ref, lower, upper)
    assert cleared is not None and profile_followed(kin, profile, lower, upper)
    assert np.abs(profile.y[:, :kin.na] - y0[:kin.na]).max() < 1e-12  # the base still
    law_miss = np.linalg.norm((kin.terms(profile.y[-1]).ee - goal)[fine.rows])
    assert search.enough < law_miss < 0.25 * model.reach()
    before = search.evaluations
    _, followed, _ = search.followed_up(law, law_miss, ref, lower, upper)
    assert search.evaluations > before
    # the follow-up is a search of the same kind from the cleared law's end: the plan's miss
    # is the closer of the law's and that search's (which one wins depends on the search,
    # so on the machine's round-off; the rule does not)
    after = Transcription(kin, profile.y[-1], fine.rows, path.lower, path.upper, path.knots)
    after_miss = search_path(after, goal, follow_up_params(params), follow_up=False).miss
    assert followed == min(law_miss, after_miss)


def test_a_path_through_a_singularity_of_its_reactionless_map_is_run_along_its_joints():
    """random6-s1 (seed 0, case 1), a 6-joint arm 1.6 m from its target: the first solved
    path passes close to a singularity of ``J_g P`` (its smallest singular value there a
    ten-thousandth of its largest), where the reactionless law cannot follow it and ends
    tenths of a metre off. Run along its joints (``exact``), the arm goes where the path
    goes; the base turns by what the midpoint rule leaves of eq. (3), which falls with the
    square of the step (16x for 4x the steps), so the path is refined until the turn is
    within ``max_base_turn`` and the plan then ends on the target."""
    from dataclasses import replace

    from reactionless.dynamics.reactionless import null_space_projector
    from reactionless.planning.capture.laws import path_law, profile_turn, progress
    from reactionless.planning.capture.plans import stopped_plan
    from reactionless.planning.capture.search import _Search
    from reactionless.planning.capture.transcription import initial_paths

    model, goal, params, kin, y0, lower, upper, path = _case_path("random6-s1", 0, 1)
    search = _Search(path, goal, params)
    Q, miss, coupling = path.solve(goal, initial_paths(path, goal, search.rng, 0), tol=search.tol)
    assert miss < search.tol and coupling < 1e-10
    law = path_law(path, Q)
    sigma = np.linspace(0.0, 1.0, 2001)
    terms = kin.terms(path._stack(law.spline(sigma)))
    singular = np.linalg.svd(terms.Jg[:, path.rows] @ null_space_projector(terms.Hbm),
                             compute_uv=False)
    assert np.min(singular[:, -1] / singular[:, 0]) < 1e-4
    reactionless = law.profile(kin, y0, params.samples)
    assert np.linalg.norm((kin.terms(reactionless.y[-1]).ee - goal)[path.rows]) > 0.05

    exact = replace(law, exact=True)
    ref = exact.profile(kin, y0, params.samples)
    along, _ = progress(ref.t, exact.ramp)
    # the joints on the path, to the lag of the law's feedback (JOINT_PATH_GAIN): 1e-4 rad
    assert np.abs(ref.y[:, kin.na:] - law.spline(along)).max() < 3e-4
    turn = profile_turn(kin, ref)
    fine = path.refined(4 * path.knots)
    Qf, miss_f, _ = fine.polish(goal, fine.resample(Q), tol=search.tol, iterations=400)
    assert miss_f < search.tol
    finer = profile_turn(kin, replace(path_law(fine, Qf), exact=True).profile(kin, y0,
                                                                            params.samples))
    assert 8.0 < turn / finer < 32.0  # the square of the step

    found = search.exact(path, Q)
    assert found is not None
    _, knots, followed, plan_miss, profile = found
    assert followed.exact and profile_turn(kin, profile) <= params.max_base_turn < finer
    assert len(knots) - 1 == 16 * path.knots and plan_miss < search.enough
    # tracked by plain computed torque (keeping the base still would hold it off the path)
    assert not stopped_plan(model, kin, y0, followed, params, t0=0.0, T=10.0, end=12.0
                            ).reactionless
    still_only = params.model_copy(update={"max_base_turn": 0.0})
    assert _Search(path, goal, still_only).exact(path, Q) is None


def test_a_goal_configuration_stuck_in_a_local_minimum_is_found_from_draws():
    """On the 6-joint arm's far case 2 of seed 0 the least squares from the start ends
    1.3 m off its target (a local minimum); from seeded draws within the bounds a goal
    configuration on it is found (the same each time), and the search's first start aims
    at it; a target beyond the reach has none."""
    from reactionless.planning.capture.transcription import (
        goal_configuration,
        initial_paths,
        reaching_configuration,
    )

    _, goal, *_, path = _case_path("anthro6-850kg", 0, 2)

    def miss(q):
        return float(np.linalg.norm(path.end_effector(q[None])[0] - goal))

    assert miss(goal_configuration(path, goal, path.q0)) > 1.0
    q_goal = reaching_configuration(path, goal, path.q0, 1e-5)
    assert q_goal is not None and miss(q_goal) < 1e-5
    lo, hi = path.bounds()
    assert np.all((q_goal >= lo) & (q_goal <= hi))
    assert np.array_equal(q_goal, reaching_configuration(path, goal, path.q0, 1e-5))
    first = initial_paths(path, goal, np.random.default_rng(0), 0, 1e-5)
    assert np.allclose(first[-1], q_goal)
    assert reaching_configuration(path, goal + [20.0, 0.0, 0.0], path.q0, 1e-5) is None


@pytest.mark.parametrize("name", ["paper-planar3", "satellite-7dof", "random5-s53", "ur10-bus"])
def test_the_reactionless_reach_is_the_null_space_basis_mapped_to_the_end_effector(name):
    """J_g P's singular values (the metric ``reactionless_reach_m_per_rad``) are those of
    J_g times an orthonormal basis of the reaction null space (eq. 8), at random starts; on
    a 5-joint spatial arm (a two-dimensional null space, three end-effector rows) the
    smallest is zero, and at the UR10's documented zero pose it is uneven (its captures
    stall: benchmarks/README.md)."""
    from reactionless.dynamics import reactionless_reach
    from reactionless.dynamics.reactionless import generalized_jacobian, reaction_null_space
    from reactionless.planning.capture.run import NO_REACH, UNEVEN_REACH
    from reactionless.planning.common import independent_rows

    a = arms.arm(name)
    rng = np.random.default_rng(5)
    rows = independent_rows(a.model)
    for _ in range(3):
        state = a.model.state(rng.uniform(a.sampling_limits[:, 0], a.sampling_limits[:, 1]))
        reach = reactionless_reach(a.model, state)
        basis = reaction_null_space(a.model, state)
        expected = np.linalg.svd(generalized_jacobian(a.model, state)[rows] @ basis,
                                 compute_uv=False)
        k = min(len(rows), basis.shape[1])
        np.testing.assert_allclose(reach[:k], expected[:k], rtol=1e-8, atol=1e-12)
        if name == "random5-s53":
            assert len(reach) == 3 and reach[-1] / reach[0] < NO_REACH
    documented = reactionless_reach(a.model, a.model.state(a.starts[0]))
    ratio = documented[-1] / documented[0]
    assert ratio < UNEVEN_REACH if name in ("ur10-bus", "random5-s53") else ratio > 0.1
