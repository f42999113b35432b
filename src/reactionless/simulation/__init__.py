"""Simulation: ODE right-hand sides, integrators, runs and their results."""

from reactionless.simulation.integrators import (
    DEFAULT_ATOL,
    DEFAULT_INTEGRATOR,
    DEFAULT_RTOL,
    INTEGRATORS,
    IntegratorSettings,
    integrate,
)
from reactionless.simulation.result import (
    PLAN_SINGULARITY_INDEX,
    PRIMITIVE,
    Q_REF,
    SINGULARITY_INDEX,
    SINGULARITY_MEASURE,
    TARGET_PATH,
    SimulationResult,
    provenance,
)
from reactionless.simulation.simulate import (
    DEFAULT_MAX_SAMPLES,
    DEFAULT_OUTPUT_DT,
    output_times,
    simulate,
)
from reactionless.simulation.system import ForwardSystem, PrescribedSystem

__all__ = [
    "PRIMITIVE",
    "Q_REF",
    "SINGULARITY_INDEX",
    "SINGULARITY_MEASURE",
    "PLAN_SINGULARITY_INDEX",
    "TARGET_PATH",
    "DEFAULT_ATOL",
    "DEFAULT_INTEGRATOR",
    "DEFAULT_MAX_SAMPLES",
    "DEFAULT_OUTPUT_DT",
    "DEFAULT_RTOL",
    "INTEGRATORS",
    "ForwardSystem",
    "IntegratorSettings",
    "PrescribedSystem",
    "SimulationResult",
    "integrate",
    "output_times",
    "provenance",
    "simulate",
]
