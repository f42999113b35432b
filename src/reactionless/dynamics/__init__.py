"""Floating-base dynamics (eq. 1-2), momentum, and the reactionless quantities (eq. 3-5)."""

from reactionless.dynamics.eom import (
    EquationsOfMotion,
    equations_of_motion,
    forward_dynamics,
    free_base_inverse_dynamics,
    generalized_forces,
)
from reactionless.dynamics.kinematics import (
    center_of_mass,
    end_effector_jacobian,
    end_effector_pose,
    end_effector_position,
    task_rows,
)
from reactionless.dynamics.momentum import centroidal_map, momentum
from reactionless.dynamics.reactionless import (
    Partition,
    coupling_inertia,
    generalized_jacobian,
    momentum_base_map,
    null_space_projector,
    partitioned_rates,
    reaction_null_space,
    singularity_index,
    task_coupling,
)

__all__ = [
    "EquationsOfMotion",
    "Partition",
    "center_of_mass",
    "centroidal_map",
    "coupling_inertia",
    "end_effector_jacobian",
    "end_effector_pose",
    "end_effector_position",
    "equations_of_motion",
    "forward_dynamics",
    "free_base_inverse_dynamics",
    "generalized_forces",
    "generalized_jacobian",
    "momentum",
    "momentum_base_map",
    "null_space_projector",
    "partitioned_rates",
    "reaction_null_space",
    "singularity_index",
    "task_coupling",
    "task_rows",
]
