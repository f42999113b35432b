"""``reactionless inspect``: model summary numbers, JSON, and one-line errors."""

import json

import numpy as np
import pytest
from oracles.coupling import mujoco_coupling_inertia, mujoco_generalized_jacobian

from reactionless.cli import main
from reactionless.dynamics import generalized_jacobian
from reactionless.inspection import default_configuration, inspect_model, resolve_model
from reactionless.model import builtin_model, planar_chain_urdf
from reactionless.validation import MujocoOracle

PAPER_START = [-1.3, 2.9, 2.6]


def run_cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def paper():
    return builtin_model("paper-planar3")


# ---------------------------------------------------------------------- library
def test_paper_robot_sizes_and_primitives(paper):
    s = inspect_model(paper)
    assert (s.n, s.m, s.degree_of_redundancy) == (3, 1, 2)
    assert [p.label for p in s.primitives] == ["P+1", "P-1", "P+2", "P-2", "P+3", "P-3"]
    assert [p.joints for p in s.primitives] == [(1, 2), (1, 2), (1, 3), (1, 3), (2, 3), (2, 3)]
    assert all(p.available for p in s.primitives)
    assert s.reach == pytest.approx(3.0)
    assert s.total_mass == pytest.approx(530.0)
    assert s.base.mass == pytest.approx(500.0)
    assert s.base.inertia[2, 2] == pytest.approx(83.61)
    assert [b.mass for b in s.links] == pytest.approx([10.0, 10.0, 10.0])
    assert [b.inertia[2, 2] for b in s.links] == pytest.approx([1.05] * 3)


def test_default_configuration_is_the_paper_start(paper):
    np.testing.assert_array_equal(default_configuration(paper), PAPER_START)
    s = inspect_model(paper)
    np.testing.assert_array_equal(s.q, PAPER_START)
    # NOTES.md: the end-effector starts at about (0.248, -0.836) m
    np.testing.assert_allclose(s.ee_position[:2], [0.248, -0.836], atol=1e-3)


@pytest.fixture(scope="module")
def paper_oracle(paper):
    return MujocoOracle(paper)


@pytest.mark.parametrize("q", [PAPER_START, [0.3803, -0.6198, 1.2867], [0.1, 0.2, -0.4]])
def test_quantities_match_an_independent_mujoco_computation(paper, paper_oracle, q):
    """H~bm (3), J_g (4), H~bh (5) and S (18) against the same quantities built from
    MuJoCo's mass matrix and body Jacobian (tests/oracles/coupling.py)."""
    s = inspect_model(paper, q)
    state = paper.state(q)
    Hbm = mujoco_coupling_inertia(paper_oracle, state)
    Jg = mujoco_generalized_jacobian(paper_oracle, state)
    scale = np.abs(Hbm).max()
    np.testing.assert_allclose(s.Hbm, Hbm, rtol=1e-12, atol=1e-12 * scale)
    np.testing.assert_allclose(s.Jg, Jg, rtol=1e-12, atol=1e-12)
    Hbh = np.linalg.solve(Jg.T, Hbm.T).T
    np.testing.assert_allclose(s.Hbh, Hbh, rtol=1e-9, atol=1e-9 * np.abs(Hbh).max())
    # S = |H~bh^d| with the dependent task velocity omega_z (third row of J_g)
    assert s.singularity_index == pytest.approx(abs(Hbh[0, 2]), rel=1e-9)
    # the null-space basis is orthonormal and annihilated by H~bm (eq. 3, 8)
    assert s.null_space.shape == (3, 2)
    np.testing.assert_allclose(Hbm @ s.null_space, 0.0, atol=1e-10 * scale)
    np.testing.assert_allclose(s.null_space.T @ s.null_space, np.eye(2), atol=1e-12)
    # every primitive direction is reactionless, a unit vector over its two joints
    for p in s.primitives:
        assert np.max(np.abs(Hbm @ p.direction)) < 1e-10 * scale
        assert np.linalg.norm(p.direction) == pytest.approx(1.0)
        idle = [j for j in range(3) if j + 1 not in p.joints]
        np.testing.assert_array_equal(p.direction[idle], 0.0)


def test_primitive_signs_follow_their_labels(paper):
    """P+k and P-k are the same direction with opposite signs."""
    s = inspect_model(paper)
    by_label = {p.label: p.direction for p in s.primitives}
    for k in (1, 2, 3):
        np.testing.assert_allclose(by_label[f"P+{k}"], -by_label[f"P-{k}"], atol=1e-15)


def test_spatial_model_has_three_constraints():
    s = inspect_model(builtin_model("satellite-7dof"))
    assert (s.n, s.m, s.degree_of_redundancy) == (7, 3, 4)
    assert len(s.primitives) == 70
    assert s.Jg.shape == (6, 7)
    assert s.null_space.shape[0] == 7
    assert s.task_rows[-1] == "omega_z"


def test_urdf_model_with_options(tmp_path):
    path = tmp_path / "chain.urdf"
    path.write_text(planar_chain_urdf(4, link_length=0.5))
    model = resolve_model(path, kind="planar", end_effector="ee")
    s = inspect_model(model)
    assert (s.n, s.m, s.degree_of_redundancy) == (4, 1, 3)
    assert len(s.primitives) == 12
    assert s.reach == pytest.approx(2.0)
    np.testing.assert_array_equal(s.q, np.zeros(4))


# ---------------------------------------------------------------------- command
def test_cli_text_report(capsys):
    code, out, err = run_cli(capsys, "inspect", "paper-planar3")
    assert code == 0, err
    assert err == ""
    assert "reactionless constraints m = 1" in out
    assert "degree of redundancy n - m = 2" in out
    assert "HDC primitives (6)" in out
    for label in ("P+1", "P-1", "P+2", "P-2", "P+3", "P-3"):
        assert label in out
    assert "singularity index S" in out and "J_g" in out and "H~bh" in out


def test_cli_json_parses_with_lists(capsys, paper):
    code, out, err = run_cli(capsys, "inspect", "paper-planar3", "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert (doc["n"], doc["m"], doc["degree_of_redundancy"]) == (3, 1, 2)
    assert len(doc["primitives"]) == 6
    assert doc["primitives"][0]["joints"] == [1, 2]
    conf = doc["configuration"]
    assert conf["q_rad"] == PAPER_START
    np.testing.assert_allclose(conf["Jg"], generalized_jacobian(paper, paper.state(PAPER_START)))
    assert isinstance(conf["reaction_null_space"], list)
    assert doc["reach_m"] == pytest.approx(3.0)


@pytest.mark.parametrize(
    "q_args", [["--q", "0.1", "0.2", "-0.4"], ["--q", "0.1,0.2,-0.4"], ["--q=0.1,0.2,-0.4"]]
)
def test_cli_q_forms(capsys, paper, q_args):
    code, out, err = run_cli(capsys, "inspect", "paper-planar3", "--json", *q_args)
    assert code == 0, err
    doc = json.loads(out)
    assert doc["configuration"]["q_rad"] == [0.1, 0.2, -0.4]
    S = inspect_model(paper, [0.1, 0.2, -0.4]).singularity_index
    assert doc["configuration"]["singularity_index"] == pytest.approx(S)


def test_cli_urdf_path(capsys, tmp_path):
    path = tmp_path / "chain.urdf"
    path.write_text(planar_chain_urdf(3))
    code, out, err = run_cli(capsys, "inspect", path, "--kind", "planar", "--json")
    assert code == 0, err
    assert json.loads(out)["m"] == 1


def test_cli_fixed_joints(capsys, tmp_path):
    path = tmp_path / "chain.urdf"
    path.write_text(planar_chain_urdf(3))
    code, out, err = run_cli(capsys, "inspect", path, "--kind", "planar",
                             "--fixed-joints", "joint2=0.3,joint3")
    assert code == 0, err
    assert "joints joint1\n" in out and "DOF n = 1" in out
    assert "note: joint 'joint2' frozen at 0.3 (fixed_joints)" in out


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["no-such-model"], "no-such-model"),
        (["paper-planar3", "--q", "1,2"], "expected 3"),
        (["paper-planar3", "--q", "a,b,c"], "--q"),
        (["paper-planar3", "--kind", "planar"], "--kind is for a URDF model"),
        (["paper-planar3", "--end-effector", "ee"], "--end-effector"),
        (["BROKEN_URDF"], "broken.urdf"),
        (["GOOD_URDF", "--end-effector", "nope"], "nope"),
        (["GOOD_URDF", "--fixed-joints", "elbow"], "'elbow' is not a moving joint"),
        (["GOOD_URDF", "--fixed-joints", "joint1=x"], "--fixed-joints"),
        (["paper-planar3", "--fixed-joints", "joint1"], "--fixed-joints is for a URDF model"),
    ],
)
def test_cli_bad_input_is_one_line(capsys, tmp_path, argv, fragment):
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'></robot")
    good = tmp_path / "good.urdf"
    good.write_text(planar_chain_urdf(3))
    names = {"BROKEN_URDF": str(broken), "GOOD_URDF": str(good)}
    argv = [names.get(a, a) for a in argv]
    fragment = names.get(fragment, fragment)
    code, out, err = run_cli(capsys, "inspect", *argv)
    assert code == 2
    assert out == ""
    assert err.startswith("reactionless: error: ")
    assert err.count("\n") == 1
    assert fragment in err


def test_prismatic_joints_are_named_with_their_units(capsys, tmp_path):
    path = tmp_path / "slide.urdf"
    text = planar_chain_urdf(3).replace(
        '<joint name="joint3" type="revolute"><parent link="link2"/><child link="link3"/>'
        '<origin xyz="1.0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>'
        '<limit lower="-1e10" upper="1e10" effort="1e10" velocity="1e10"/>',
        '<joint name="joint3" type="prismatic"><parent link="link2"/><child link="link3"/>'
        '<origin xyz="1.0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>'
        '<limit lower="0" upper="0.3" effort="100" velocity="0.2"/>')
    assert 'type="prismatic"' in text
    path.write_text(text)
    model = resolve_model(path, kind="planar")
    assert model.prismatic.tolist() == [False, False, True]
    code, out, err = run_cli(capsys, "inspect", path, "--kind", "planar")
    assert code == 0, err
    assert "joint3  [0, 0.3]  rate 0.2  (prismatic: m, m/s)" in out
    assert "joint1  [-inf, inf]  rate inf\n" in out
    code, out, err = run_cli(capsys, "inspect", path, "--kind", "planar", "--json")
    assert json.loads(out)["prismatic_joints"] == ["joint3"]


def test_the_reactionless_reach_is_reported_and_read(capsys, paper, monkeypatch):
    from reactionless.dynamics import generalized_jacobian, reaction_null_space

    state = paper.state(PAPER_START)
    summary = inspect_model(paper, PAPER_START)
    expected = np.linalg.svd(generalized_jacobian(paper, state)[:2]
                             @ reaction_null_space(paper, state), compute_uv=False)
    np.testing.assert_allclose(summary.reactionless_reach, expected, rtol=1e-10)
    code, out, err = run_cli(capsys, "inspect", "paper-planar3", "--json")
    reach = json.loads(out)["configuration"]["reactionless_reach_m_per_rad"]
    np.testing.assert_allclose(reach, expected, rtol=1e-10)
    text = summary.to_text()
    assert "reactionless reach (J_g P's singular values) = [0.9977, 0.3635] m/rad" in text
    assert "barely move" not in text
    monkeypatch.setattr("reactionless.inspection.UNEVEN_REACH", 1.0)
    assert "reactionless joint motions barely move the end-effector in one direction" in (
        summary.to_text())
