"""Floating-base dynamics (eq. 1-2), momentum, and the reactionless quantities (eq. 3-18)."""

from reactionless.dynamics.eom import (
    EquationsOfMotion,
    equations_of_motion,
    forward_dynamics,
    free_base_inverse_dynamics,
    generalized_forces,
)
from reactionless.dynamics.impact import GraspImpact, WeldImpact, grasp_impact, weld_impact
from reactionless.dynamics.kinematics import (
    center_of_mass,
    dependent_rows,
    end_effector_jacobian,
    end_effector_pose,
    end_effector_position,
    end_effector_velocity,
    independent_rows,
    task_rows,
)
from reactionless.dynamics.momentum import centroidal_map, momentum
from reactionless.dynamics.pipeline import KinematicPass, kinematic_pass
from reactionless.dynamics.reactionless import (
    NO_REACH,
    UNEVEN_REACH,
    Partition,
    coupling_derivative,
    coupling_inertia,
    coupling_to_task,
    generalized_jacobian,
    momentum_base_map,
    normalised_singularity_index,
    null_direction,
    null_space_projector,
    partitioned_rates,
    primitive_joint_rates,
    reaction_null_space,
    reactionless_reach,
    singularity_index,
    task_coupling,
    task_normalised_singularity_index,
    task_singularity_index,
)

__all__ = [
    "NO_REACH", "UNEVEN_REACH", "EquationsOfMotion", "GraspImpact", "KinematicPass",
    "Partition", "center_of_mass",
    "centroidal_map",
    "coupling_derivative", "coupling_inertia", "coupling_to_task", "dependent_rows",
    "end_effector_jacobian",
    "end_effector_pose", "end_effector_position", "end_effector_velocity",
    "equations_of_motion", "forward_dynamics", "grasp_impact",
    "free_base_inverse_dynamics", "generalized_forces", "generalized_jacobian", "independent_rows",
    "kinematic_pass", "momentum", "momentum_base_map", "normalised_singularity_index",
    "null_direction", "null_space_projector", "partitioned_rates", "primitive_joint_rates",
    "reaction_null_space", "reactionless_reach", "singularity_index", "task_coupling",
    "task_normalised_singularity_index", "task_singularity_index", "task_rows", "WeldImpact",
    "weld_impact",
]
