"""Writing a run's outputs into a directory, all or nothing.

A run directory holds these files:

``trajectory.csv``
    One row per sample (:meth:`SimulationResult.to_csv`).
``metrics.json``
    Metrics, settings and versions (:meth:`SimulationResult.to_json`).
``scenario.resolved.toml``
    The scenario with every default filled in (:meth:`Scenario.to_toml`); running it
    repeats the run.
``absorption.csv``
    For a run whose capture is followed by holding the target (``absorb_duration``), that
    hold's samples (the trajectory's state, momentum and torque columns; the robot with the
    target welded on).
``model.urdf``
    For a URDF model, a copy of the URDF; the resolved scenario names it relatively, so
    the folder can be moved or copied to another machine and run again.

Directories are written atomically: the files go into a hidden sibling directory that is
renamed into place only when everything has been written, so a failure leaves no partial
directory behind. :func:`atomic_directory` is the building block, usable for a directory
of run sub-directories too (each :func:`write_run` inside it is atomic as well).
"""

from __future__ import annotations

import fnmatch
import os
import secrets
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

from reactionless import interrupts
from reactionless.errors import ReactionlessError

if TYPE_CHECKING:
    from reactionless.scenario.scenario import Scenario
    from reactionless.simulation import SimulationResult

TRAJECTORY_FILE = "trajectory.csv"
METRICS_FILE = "metrics.json"
RESOLVED_FILE = "scenario.resolved.toml"
MODEL_FILE = "model.urdf"
ABSORPTION_FILE = "absorption.csv"
RUN_FILES = (TRAJECTORY_FILE, METRICS_FILE, RESOLVED_FILE)

#: Every file a run folder gets from ``reactionless`` (the run, ``--animate``,
#: ``--report``): anything else in it is the user's, and replacing the folder needs
#: ``force``.
RUN_FOLDER_FILES = (*RUN_FILES, MODEL_FILE, ABSORPTION_FILE, "report.html", "animation.gif",
                    "animation.mp4", "animation-vs-*.gif", "animation-vs-*.mp4")


#: Temporary folders of the :func:`atomic_directory` blocks running in this process.
_PENDING: set[Path] = set()


def discard_pending() -> None:
    """Remove every temporary folder of a running :func:`atomic_directory` (a hard exit)."""
    for tmp in list(_PENDING):
        shutil.rmtree(tmp, ignore_errors=True)
        _PENDING.discard(tmp)


class OutputError(ReactionlessError):
    """An output directory cannot be written (for instance it holds unrelated files)."""


def check_output_dir(out_dir: str | Path, *, marker: str = METRICS_FILE,
                     own: tuple[str, ...] | None = None, force: bool = False) -> Path:
    """Check, before any work, that ``out_dir`` can receive outputs; return it absolute.

    A directory may be replaced only if it is empty or holds ``marker`` (that is, it is
    an earlier output of the same kind); anything else is refused rather than deleted.
    With ``own`` (file-name patterns, such as :data:`RUN_FOLDER_FILES`), an earlier output
    that also holds other files is refused too, unless ``force``.

    Raises
    ------
    OutputError
        If ``out_dir`` is a file, the file-system root, a directory of other content, or an
        earlier output with files it did not write (without ``force``).
    """
    out = Path(os.path.abspath(out_dir))
    if not out.name:
        raise OutputError(f"{out_dir}: cannot write outputs into the root directory")
    if out.is_symlink():
        raise OutputError(f"{out_dir}: is a symbolic link; give the directory itself")
    if out.exists() and not out.is_dir():
        raise OutputError(f"{out_dir}: exists and is not a directory")
    if out.is_dir() and any(out.iterdir()) and not (out / marker).is_file():
        raise OutputError(
            f"{out_dir}: exists and is not an earlier output (no {marker}); "
            "choose another --out or remove it"
        )
    if own is not None and not force and out.is_dir():
        foreign = sorted(p.name for p in out.iterdir()
                         if not any(fnmatch.fnmatch(p.name, pattern) for pattern in own))
        if foreign:
            raise OutputError(
                f"{out_dir}: holds files a run did not write ({', '.join(foreign[:3])}"
                f"{', ...' if len(foreign) > 3 else ''}); replacing it would delete them: "
                "choose another --out, move them, or pass --force"
            )
    return out


@contextmanager
def atomic_directory(out_dir: str | Path, *, marker: str = METRICS_FILE,
                     own: tuple[str, ...] | None = None, force: bool = False
                     ) -> Iterator[Path]:
    """Yield a temporary directory that becomes ``out_dir`` when the block succeeds.

    The temporary directory is a hidden sibling of ``out_dir`` (same file system, so the
    final rename is atomic). If the block raises, it is removed, together with any parent
    folders created for it, and ``out_dir`` is left as it was. An earlier output at
    ``out_dir`` (see :func:`check_output_dir`) is replaced.

    Parameters
    ----------
    out_dir : str or Path
        The directory to create or replace.
    marker : str
        The file that identifies a replaceable earlier output.
    own, force : see :func:`check_output_dir`.

    Raises
    ------
    OutputError
        If ``out_dir`` may not be replaced.
    """
    out = check_output_dir(out_dir, marker=marker, own=own, force=force)
    created: list[Path] = []
    tmp = None
    try:
        _make_parents(out.parent, created)
        tmp = _fresh_sibling(out, "tmp")
        _PENDING.add(tmp)
        yield tmp
        check_output_dir(out_dir, marker=marker, own=own, force=force)
        interrupts.hold_from_here()  # the output is whole: a signal no longer undoes it
        _move_into_place(tmp, out)
    except BaseException:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        for folder in reversed(created):
            try:
                folder.rmdir()
            except OSError:
                break
        raise
    finally:
        _PENDING.discard(tmp)


def write_run(result: SimulationResult, scenario: Scenario, out_dir: str | Path, *,
              force: bool = False) -> Path:
    """Write ``trajectory.csv``, ``metrics.json`` and ``scenario.resolved.toml`` atomically.

    A URDF model's file is copied to ``model.urdf``, which the resolved scenario names.

    Parameters
    ----------
    result : SimulationResult
        The run.
    scenario : Scenario
        The scenario that produced it (anything with a ``to_toml()`` method).
    out_dir : str or Path
        Target directory; created (with its parents), or replaced if it holds an earlier
        run and nothing else (:data:`RUN_FOLDER_FILES`), or whatever else with ``force``.

    Returns
    -------
    Path
        ``out_dir``, absolute.
    """
    with atomic_directory(out_dir, own=RUN_FOLDER_FILES, force=force) as tmp:
        urdf = getattr(scenario, "urdf_text", None)
        if urdf is not None:
            (tmp / MODEL_FILE).write_text(urdf)
            (tmp / RESOLVED_FILE).write_text(scenario.to_toml(urdf=MODEL_FILE))
        else:
            (tmp / RESOLVED_FILE).write_text(scenario.to_toml())
        result.to_json(tmp / METRICS_FILE)
        result.to_csv(tmp / TRAJECTORY_FILE)
        if result.absorption is not None:
            result.absorption.to_csv(tmp / ABSORPTION_FILE)
    return Path(os.path.abspath(out_dir))


# ---------------------------------------------------------------------- helpers
def _make_parents(folder: Path, created: list[Path]) -> None:
    """Create ``folder`` and its missing parents, appending each one made to ``created``."""
    missing = []
    while not folder.exists():
        missing.append(folder)
        folder = folder.parent
    for path in reversed(missing):
        try:
            path.mkdir()
        except FileExistsError:
            continue
        created.append(path)


def _fresh_sibling(out: Path, tag: str) -> Path:
    """Create and return a new hidden directory next to ``out``."""
    while True:
        path = out.with_name(f".{out.name}.{tag}-{secrets.token_hex(4)}")
        try:
            path.mkdir()
        except FileExistsError:
            continue
        return path


def _move_into_place(tmp: Path, out: Path) -> None:
    """Rename ``tmp`` to ``out``, replacing an existing ``out`` directory."""
    if not out.exists():
        os.rename(tmp, out)
        return
    old = out.with_name(f".{out.name}.old-{secrets.token_hex(4)}")
    os.rename(out, old)
    try:
        os.rename(tmp, out)
    except BaseException:
        os.rename(old, out)
        raise
    shutil.rmtree(old, ignore_errors=True)
