"""Random states for checks against an oracle (seeded by the caller's generator)."""

from __future__ import annotations

import numpy as np

from reactionless.model.robot import PLANAR, FloatingBaseModel, State


def random_state(model: FloatingBaseModel, rng: np.random.Generator, *, joint_range: float = np.pi,
                 rate_scale: float = 1.0, base_twist: bool = True,
                 position_scale: float = 1.0) -> State:
    """Draw a random :class:`State`: rotated, moving base (unless ``base_twist=False``).

    Parameters
    ----------
    model : FloatingBaseModel
        The robot the state is for.
    rng : numpy.random.Generator
        Source of randomness (seed it for reproducible tests).
    joint_range : float
        Joint angles are uniform in ``[-joint_range, joint_range]``, rad.
    rate_scale : float
        Joint rates and base twist components are normal with this deviation (rad/s, m/s).
    base_twist : bool
        Give the base a non-zero random twist (otherwise it is at rest).
    position_scale : float
        Deviation of the base position components, m.

    Returns
    -------
    State
        A spatial base gets a uniformly random attitude; a planar one a random yaw.
    """
    n = model.n
    q = rng.uniform(-joint_range, joint_range, n)
    qd = rate_scale * rng.standard_normal(n)
    if model.kind == PLANAR:
        v = rate_scale * rng.standard_normal(2) if base_twist else np.zeros(2)
        w = rate_scale * rng.standard_normal() if base_twist else 0.0
        return model.state(q, qd=qd,
                           base_position=[*(position_scale * rng.standard_normal(2)), 0.0],
                           base_yaw=rng.uniform(-np.pi, np.pi),
                           base_linear_velocity=[v[0], v[1], 0.0],
                           base_angular_velocity=[0.0, 0.0, w])
    twist = rate_scale * rng.standard_normal(6) if base_twist else np.zeros(6)
    # the quaternion is normalised by model.state: uniform on SO(3)
    return model.state(q, qd=qd, base_position=position_scale * rng.standard_normal(3),
                       base_quaternion=rng.standard_normal(4), base_linear_velocity=twist[:3],
                       base_angular_velocity=twist[3:])
