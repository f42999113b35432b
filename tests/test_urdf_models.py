"""URDF robots: base and end-effector selection, joint types, inertias, planar vs spatial."""

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from reactionless import FloatingBaseModel, ModelError, builtin_model
from reactionless.dynamics import (
    center_of_mass,
    coupling_inertia,
    end_effector_pose,
    end_effector_position,
    equations_of_motion,
    forward_dynamics,
)
from reactionless.model import planar_chain_urdf
from reactionless.validation import assert_relative

DATA = Path(__file__).parent / "data"
BRANCHED = DATA / "branched_satellite.urdf"
ARM7 = DATA / "arm7_satellite.urdf"

#: Link masses of branched_satellite.urdf (kg); `world`, `a_tool` have none.
BRANCHED_MASSES = {
    "satellite": 350.0, "solar_panel": 20.0,
    "a_link1": 6.0, "a_link2": 5.0, "a_link3": 4.0, "a_link4": 2.0,
    "b_link1": 4.0, "b_link2": 3.0, "b_camera": 1.5, "antenna": 2.0,
}


def rpy_matrix(roll, pitch, yaw):
    """URDF rpy: fixed-axis X, then Y, then Z: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch),
                              np.cos(yaw), np.sin(yaw))
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


@pytest.fixture(scope="module")
def branched():
    return FloatingBaseModel.from_urdf(BRANCHED, base_link="satellite")


# ---------------------------------------------------------------------- base link
def test_base_link_chosen_by_name(branched):
    assert branched.base_link == "satellite"
    assert branched.kind == "spatial" and branched.nb == 6
    assert branched.n == 7
    assert set(branched.joint_names) == {
        "a_joint1", "a_joint2", "a_joint3", "a_joint4", "b_joint1", "b_joint2", "c_antenna"
    }
    frames = {f.name for f in branched.pin_model.frames}
    assert "world" not in frames and "world_to_satellite" not in frames


def test_default_base_is_the_root_link():
    model = FloatingBaseModel.from_urdf(BRANCHED)
    assert model.base_link == "world"
    assert model.n == 7
    assert model.total_mass == pytest.approx(sum(BRANCHED_MASSES.values()), rel=1e-14)


def test_same_robot_whichever_link_carries_the_base(branched):
    """Rooted at `world` with its pose chosen so that the satellite sits where it sits in
    the satellite-rooted model, the two models are the same robot."""
    rooted_at_world = FloatingBaseModel.from_urdf(BRANCHED)
    R_ws = rpy_matrix(0.1, -0.2, 0.3)  # joint world_to_satellite
    p_ws = np.array([1.0, -2.0, 0.5])
    R_sat = rpy_matrix(0.4, 0.2, -0.7)
    p_sat = np.array([0.3, 0.1, -0.2])
    R_w, p_w = R_sat @ R_ws.T, p_sat - R_sat @ R_ws.T @ p_ws  # X_world = X_sat X_ws^-1
    q = np.linspace(-1.0, 1.2, 7)
    qd = np.linspace(0.5, -0.3, 7)
    a = branched.state(q, qd=qd, base_position=p_sat,
                       base_quaternion=pin.Quaternion(R_sat).coeffs())
    b = rooted_at_world.state(q, qd=qd, base_position=p_w,
                              base_quaternion=pin.Quaternion(R_w).coeffs())
    pa, Ra = end_effector_pose(branched, a)
    pb, Rb = end_effector_pose(rooted_at_world, b)
    np.testing.assert_allclose(pa, pb, atol=1e-12)
    np.testing.assert_allclose(Ra, Rb, atol=1e-12)
    np.testing.assert_allclose(center_of_mass(branched, a), center_of_mass(rooted_at_world, b),
                               atol=1e-12)
    # the joint-space inertia and the reactionless constraint do not depend on the base frame
    assert_relative(equations_of_motion(branched, a).H_m,
                    equations_of_motion(rooted_at_world, b).H_m, 1e-12, "H_m")
    assert_relative(coupling_inertia(branched, a), coupling_inertia(rooted_at_world, b),
                    1e-12, "H~bm")


def test_base_link_deep_in_the_tree_keeps_its_subtree_only():
    model = FloatingBaseModel.from_urdf(BRANCHED, base_link="a_link2")
    assert model.joint_names == ("a_joint3", "a_joint4")
    assert model.total_mass == pytest.approx(5.0 + 4.0 + 2.0, rel=1e-14)
    assert model.ee_frame == "a_tool"


def test_unknown_base_link_is_a_model_error():
    with pytest.raises(ModelError, match="base link 'bus' not found"):
        FloatingBaseModel.from_urdf(BRANCHED, base_link="bus")


# ---------------------------------------------------------------------- end-effector
def test_default_end_effector_is_the_last_link_of_the_longest_chain(branched):
    assert branched.ee_frame == "a_tool"  # the fixed tool frame at arm A's tip
    assert FloatingBaseModel.from_urdf(ARM7).ee_frame == "tool"
    chain = FloatingBaseModel.from_urdf(planar_chain_urdf(3), kind="planar")
    assert chain.ee_frame == "ee"
    # the tip of link 3, at q = 0: mount 0.5 m plus three 1 m links along x
    np.testing.assert_allclose(end_effector_position(chain, chain.state(np.zeros(3))),
                               [3.5, 0.0, 0.0], atol=1e-14)


def test_end_effector_chosen_by_name(branched):
    model = FloatingBaseModel.from_urdf(BRANCHED, base_link="satellite", end_effector="b_camera")
    assert model.ee_frame == "b_camera"
    s = model.state(np.zeros(7))
    assert not np.allclose(end_effector_position(model, s), end_effector_position(branched, s))
    with pytest.raises(ModelError, match="end-effector 'gripper' not found"):
        FloatingBaseModel.from_urdf(BRANCHED, end_effector="gripper")


# ---------------------------------------------------------------------- joints
def test_continuous_joint_is_one_unbounded_coordinate(branched):
    pm = branched.pin_model
    assert pm.nq == 7 + 7 and pm.nv == 6 + 7  # one coordinate per arm joint
    for name in ("a_joint3", "c_antenna"):
        joint = pm.joints[pm.getJointId(name)]
        assert joint.nq == 1 and joint.nv == 1
    # no limits: a full turn is the same pose, and many turns are allowed
    k = branched.joint_names.index("a_joint3")
    q = np.linspace(0.2, 0.8, 7)
    for turns in (1, 15):
        q2 = q.copy()
        q2[k] += 2 * np.pi * turns
        pa, Ra = end_effector_pose(branched, branched.state(q))
        pb, Rb = end_effector_pose(branched, branched.state(q2))
        np.testing.assert_allclose(pa, pb, atol=1e-12)
        np.testing.assert_allclose(Ra, Rb, atol=1e-12)


def test_fixed_links_carry_their_mass(branched):
    assert branched.total_mass == pytest.approx(sum(BRANCHED_MASSES.values()), rel=1e-14)
    frames = {f.name for f in branched.pin_model.frames}
    assert {"solar_panel", "b_camera", "a_tool"} <= frames
    # The panel is fixed to the base: it is in the base body's inertia (about the base
    # origin, in the base frame), as satellite + panel computed here by hand.
    R_panel = rpy_matrix(0.0, 0.0, 0.2)
    p_panel_com = np.array([0.0, 0.8, 0.0]) + R_panel @ np.array([0.0, 0.6, 0.0])
    p_sat_com = np.array([0.02, -0.01, 0.03])
    base = branched.pin_model.inertias[1]
    assert base.mass == pytest.approx(370.0, rel=1e-14)
    np.testing.assert_allclose(base.lever, (350.0 * p_sat_com + 20.0 * p_panel_com) / 370.0,
                               atol=1e-14)


def test_inertial_origin_rotation_is_applied(branched):
    """a_link1: inertia given in a frame rotated by rpy = (0.1, -0.2, 0.3) at xyz."""
    inertia = branched.pin_model.inertias[branched.pin_model.getJointId("a_joint1")]
    I_urdf = np.array([[0.060, 0.002, -0.001], [0.002, 0.055, 0.003], [-0.001, 0.003, 0.020]])
    R = rpy_matrix(0.1, -0.2, 0.3)
    assert inertia.mass == pytest.approx(6.0)
    np.testing.assert_allclose(inertia.lever, [0.0, 0.01, 0.15], atol=1e-15)
    np.testing.assert_allclose(inertia.inertia, R @ I_urdf @ R.T, atol=1e-15)


@pytest.mark.parametrize(
    "joint, message",
    [('type="floating"', "type 'floating'"), ('type="planar"', "type 'planar'")],
)
def test_unsupported_joint_types_are_model_errors(joint, message):
    text = BRANCHED.read_text().replace('name="c_antenna" type="continuous"',
                                        f'name="c_antenna" {joint}')
    with pytest.raises(ModelError, match=message):
        FloatingBaseModel.from_urdf(text)


def _with_prismatic_b_joint2() -> str:
    """branched_satellite.urdf with arm B's elbow a slide along a tilted axis."""
    text = BRANCHED.read_text()
    old = ('<joint name="b_joint2" type="revolute">\n'
           '    <parent link="b_link1"/><child link="b_link2"/>\n'
           '    <origin xyz="0 0 0.4" rpy="0 0 0"/>\n'
           '    <axis xyz="0 1 0"/>\n'
           '    <limit lower="-2.0" upper="2.0" effort="100" velocity="2"/>')
    assert old in text
    return text.replace(old, '<joint name="b_joint2" type="prismatic">\n'
                        '    <parent link="b_link1"/><child link="b_link2"/>\n'
                        '    <origin xyz="0 0 0.4" rpy="0.2 -0.1 0.3"/>\n'
                        '    <axis xyz="0 0.6 0.8"/>\n'
                        '    <limit lower="-0.2" upper="0.2" effort="100" velocity="0.5"/>')


def test_frozen_joints_are_the_full_model_at_their_positions():
    text = _with_prismatic_b_joint2()
    full = FloatingBaseModel.from_urdf(text, base_link="satellite", end_effector="a_tool")
    # a revolute joint behind a rotated origin, a tilted slide, a continuous joint at zero
    frozen = {"a_joint1": 0.4, "b_joint2": 0.05, "c_antenna": 0.0}
    part = FloatingBaseModel.from_urdf(text, base_link="satellite", end_effector="a_tool",
                                       fixed_joints=frozen)
    assert part.n == full.n - 3 and not set(frozen) & set(part.joint_names)
    assert [note for note in part.notes if "frozen" in note] == [
        f"joint '{name}' frozen at {v:g} (fixed_joints)" for name, v in frozen.items()]
    rng = np.random.default_rng(3)
    q_part = rng.uniform(-1.0, 1.0, part.n)
    q_full = np.array([frozen.get(name, 0.0) for name in full.joint_names])
    kept = [full.joint_names.index(name) for name in part.joint_names]
    q_full[kept] = q_part
    s_full, s_part = full.state(q_full), part.state(q_part)
    np.testing.assert_allclose(end_effector_position(part, s_part),
                               end_effector_position(full, s_full), atol=1e-12)
    np.testing.assert_allclose(coupling_inertia(part, s_part),
                               coupling_inertia(full, s_full)[:, kept], atol=1e-12)
    M_full = equations_of_motion(full, s_full).mass_matrix
    idx = list(range(6)) + [6 + k for k in kept]
    np.testing.assert_allclose(equations_of_motion(part, s_part).mass_matrix,
                               M_full[np.ix_(idx, idx)], atol=1e-12)


def test_a_mimic_joint_is_refused_unless_frozen():
    text = BRANCHED.read_text().replace(
        '<parent link="b_link1"/><child link="b_link2"/>',
        '<parent link="b_link1"/><child link="b_link2"/>\n'
        '    <mimic joint="a_joint2" multiplier="1"/>')
    assert "<mimic" in text
    with pytest.raises(ModelError, match="'b_joint2' is a mimic joint .*fixed_joints"):
        FloatingBaseModel.from_urdf(text, base_link="satellite")
    model = FloatingBaseModel.from_urdf(text, base_link="satellite", fixed_joints=["b_joint2"])
    assert "b_joint2" not in model.joint_names and model.n == 6


@pytest.mark.parametrize("fixed, message", [
    (["b_link2"], "'b_link2' is not a moving joint of the URDF; its moving joints are"),
    (["panel_mount"], "'panel_mount' is not a moving joint"),
    ({"a_joint1": float("nan")}, "'a_joint1' needs a finite position"),
    ({"a_joint1": "x"}, "'a_joint1' needs a finite position, not 'x'"),
])
def test_bad_fixed_joints_are_model_errors(fixed, message):
    with pytest.raises(ModelError, match=message):
        FloatingBaseModel.from_urdf(BRANCHED, base_link="satellite", fixed_joints=fixed)


def test_file_and_text_give_the_same_model(branched):
    from_text = FloatingBaseModel.from_urdf(BRANCHED.read_text(), base_link="satellite")
    s = branched.state(np.linspace(-0.5, 0.5, 7), qd=np.ones(7))
    np.testing.assert_array_equal(equations_of_motion(branched, s).mass_matrix,
                                  equations_of_motion(from_text, s).mass_matrix)


# ---------------------------------------------------------------------- planar vs spatial
def test_planar_and_spatial_models_of_the_paper_robot_agree():
    planar = builtin_model("paper-planar3")
    spatial = FloatingBaseModel.from_urdf(planar_chain_urdf(3), kind="spatial")
    assert (planar.nb, planar.m, planar.degree_of_redundancy) == (3, 1, 2)
    assert (spatial.nb, spatial.m, spatial.degree_of_redundancy) == (6, 3, 0)
    rows = np.r_[0, 1, 5, 6:9]  # x, y, yaw and the joints of the spatial coordinates
    rng = np.random.default_rng(21)
    for _ in range(4):
        kw = dict(qd=rng.standard_normal(3), base_position=[*rng.standard_normal(2), 0.0],
                  base_yaw=rng.uniform(-np.pi, np.pi),
                  base_linear_velocity=[*rng.standard_normal(2), 0.0],
                  base_angular_velocity=[0.0, 0.0, rng.standard_normal()])
        q = rng.uniform(-np.pi, np.pi, 3)
        sp, ss = planar.state(q, **kw), spatial.state(q, **kw)
        ep, es = equations_of_motion(planar, sp), equations_of_motion(spatial, ss)
        assert_relative(ep.mass_matrix, es.mass_matrix[np.ix_(rows, rows)], 1e-13, "M")
        assert_relative(ep.bias, es.bias[rows], 1e-13, "bias")
        tau = rng.standard_normal(3)
        a_p, qdd_p = forward_dynamics(planar, sp, tau)
        a_s, qdd_s = forward_dynamics(spatial, ss, tau)
        assert_relative(qdd_p, qdd_s, 1e-12, "qdd")
        assert_relative(a_p, a_s[[0, 1, 5]], 1e-12, "base acceleration")
        np.testing.assert_allclose(a_s[[2, 3, 4]], 0.0, atol=1e-12)  # stays in the plane
        assert_relative(coupling_inertia(planar, sp), coupling_inertia(spatial, ss)[2:3],
                        1e-12, "H~bm z row")


def test_planar_model_rejects_out_of_plane_states():
    planar = builtin_model("paper-planar3")
    with pytest.raises(ModelError, match="x, y and yaw only"):
        planar.state(np.zeros(3), base_angular_velocity=[0.1, 0.0, 0.0])
    with pytest.raises(ModelError, match="yaw rotation"):
        planar.state(np.zeros(3), base_quaternion=[1.0, 0.0, 0.0, 0.0])


@pytest.mark.parametrize("axis, message", [
    ("0 0 0", r"axis \[0\.0, 0\.0, 0\.0\]: a joint axis must be a finite, non-zero vector"),
    ("0 nan 1", "a joint axis must be a finite, non-zero vector"),
    ("0 1", "xyz='0 1' is not three numbers"),
])
def test_a_bad_joint_axis_is_a_model_error(axis, message):
    old = ('<limit lower="-3.1" upper="3.1" effort="100" velocity="2"/>\n  </joint>\n'
           '  <link name="a_link1">')
    text = BRANCHED.read_text()
    assert text.count('<axis xyz="0 0 1"/>\n    ' + old) == 1
    text = text.replace('<axis xyz="0 0 1"/>\n    ' + old, f'<axis xyz="{axis}"/>\n    ' + old)
    with pytest.raises(ModelError, match=f"joint 'a_joint1'.*{message}"):
        FloatingBaseModel.from_urdf(text, base_link="satellite")


@pytest.mark.parametrize("ee", ["satellite", "solar_panel"])
def test_an_end_effector_no_joint_moves_is_a_model_error(ee):
    with pytest.raises(ModelError, match=f"end-effector '{ee}' is fixed to the base link "
                                         "'satellite': no joint moves it"):
        FloatingBaseModel.from_urdf(BRANCHED, base_link="satellite", end_effector=ee)
