"""Scenario files and run outputs.

A scenario (TOML) names a robot, its start state, a strategy with its parameters and the
simulation settings; :class:`Scenario` validates it completely before anything runs and
:func:`write_run` writes a run's ``trajectory.csv``, ``metrics.json`` and
``scenario.resolved.toml`` atomically.
"""

from reactionless.scenario.output import (
    METRICS_FILE,
    RESOLVED_FILE,
    RUN_FILES,
    TRAJECTORY_FILE,
    OutputError,
    atomic_directory,
    check_output_dir,
    write_run,
)
from reactionless.scenario.scenario import Scenario, load_scenario

__all__ = [
    "METRICS_FILE",
    "RESOLVED_FILE",
    "RUN_FILES",
    "TRAJECTORY_FILE",
    "OutputError",
    "Scenario",
    "atomic_directory",
    "check_output_dir",
    "load_scenario",
    "write_run",
]
