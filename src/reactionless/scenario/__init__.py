"""Scenario files and run outputs.

A scenario (TOML) names a robot, its start state, a strategy with its parameters and the
simulation settings; :class:`Scenario` validates it completely before anything runs and
:func:`write_run` writes a run's ``trajectory.csv``, ``metrics.json`` and
``scenario.resolved.toml`` atomically; :func:`load_run` reads such a directory back and
:func:`animate_runs` renders it (or two side by side) as a GIF / MP4.
"""

from reactionless.scenario.output import (
    METRICS_FILE,
    MODEL_FILE,
    RESOLVED_FILE,
    RUN_FILES,
    RUN_FOLDER_FILES,
    TRAJECTORY_FILE,
    OutputError,
    atomic_directory,
    check_output_dir,
    write_run,
)
from reactionless.scenario.run_dir import (
    ANIMATION_FORMATS,
    Animation,
    LoadedRun,
    RunDirectoryError,
    animate_runs,
    animation_stem,
    load_run,
    read_json_object,
)
from reactionless.scenario.scenario import Scenario, load_scenario

__all__ = [
    "ANIMATION_FORMATS",
    "METRICS_FILE",
    "RESOLVED_FILE",
    "MODEL_FILE",
    "RUN_FILES",
    "RUN_FOLDER_FILES",
    "TRAJECTORY_FILE",
    "Animation",
    "LoadedRun",
    "OutputError",
    "RunDirectoryError",
    "Scenario",
    "animate_runs",
    "animation_stem",
    "atomic_directory",
    "check_output_dir",
    "load_run",
    "load_scenario",
    "read_json_object",
    "write_run",
]
