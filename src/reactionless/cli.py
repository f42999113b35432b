"""The ``reactionless`` command line.

Commands
--------
``reactionless run SCENARIO --out DIR [--quiet] [--verbose]``
    Run one scenario file and write ``trajectory.csv``, ``metrics.json`` and
    ``scenario.resolved.toml`` into DIR.
``reactionless models [--json]``
    List the built-in robot models.
``reactionless inspect MODEL [--q Q1,Q2,...] [--json]``
    Describe a robot model (masses, DOF, constraints, primitives, reach) and evaluate
    ``H~bm``, the reaction null space, ``J_g``, ``H~bh`` and ``S`` at a configuration.
``reactionless animate DIR [--vs OTHER_DIR] [--format auto|gif|mp4]``
    Render a run directory as ``DIR/animation.gif`` (and ``.mp4`` with ffmpeg).
``reactionless paper --out DIR [--model NAME] [--no-figures] [--primitive-speed RAD_S]``
    Reproduce the paper's experiments: one sub-directory per strategy, the figures,
    ``metrics.json`` with the claims checked, and ``summary.md``; ``--model
    satellite-7dof`` repeats the comparison on the 7-DOF arm.
``reactionless report DIR``
    Write ``DIR/report.html`` for a run directory or a paper output: one self-contained
    page (scenario, provenance, metrics, figures, animation; the paper's claims). ``run``
    and ``paper`` take ``--report`` to write it straight after.
``reactionless sweep SWEEP --out DIR [--workers N] [--scheduler ADDRESS|local] [--keep ...]``
    Run the scenarios a sweep file generates, in chunks on a local process pool or a Dask
    cluster, into ``DIR/chunks/*.parquet`` and ``DIR/results.parquet``; resumable.
``reactionless sweep-report DIR``
    Write ``DIR/sweep_report.html``: success rate and metrics against the axes, the worst
    runs with their scenarios (``DIR/worst/``).

Exit codes: 0 success; 1 the run finished with status ``failed`` (its outputs are still
written); 2 bad input (usage, scenario, model, output directory), reported as one line
``reactionless: error: ...`` on stderr, with nothing written; 130 interrupted (SIGINT or
SIGTERM: the line ``reactionless: interrupted``, nothing half-written).

Adding a command is one decorated function: ``@command(name, help, *arguments,
loads=(...))`` where each argument is :func:`arg` with
:meth:`argparse.ArgumentParser.add_argument`'s parameters and ``loads`` names the modules
the command needs (imported by :func:`main` with the garbage collector paused, see
:func:`load_modules`); the function takes the parsed namespace and returns the exit code.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import json
import os
import sys
import time
import warnings
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

# The console script's signal handlers are installed by the package's ``__init__``, first.
from reactionless import __version__, interrupts
from reactionless.errors import ReactionlessError
from reactionless.model import BUILTIN_MODELS, builtin_model

PROG = "reactionless"
EXIT_OK = 0
EXIT_RUN_FAILED = 1
EXIT_BAD_INPUT = 2


# ---------------------------------------------------------------------- command registry
@dataclass(frozen=True)
class Arg:
    """One ``add_argument`` call: positional flags and keyword options."""

    flags: tuple[str, ...]
    options: dict


def arg(*flags: str, **options) -> Arg:
    """Describe an argument of a command (same parameters as ``add_argument``)."""
    return Arg(flags, options)


@dataclass(frozen=True)
class Command:
    """A registered sub-command."""

    name: str
    help: str
    arguments: tuple[Arg, ...]
    handler: Callable[[argparse.Namespace], int]
    loads: tuple[str, ...] = ()


COMMANDS: dict[str, Command] = {}


def command(name: str, help: str, *arguments: Arg, loads: tuple[str, ...] = ()):
    """Register the decorated function ``fn(args) -> int`` as the sub-command ``name``.

    ``loads``: the modules the command needs, imported before it runs (:func:`main`).
    """

    def deco(fn: Callable[[argparse.Namespace], int]):
        COMMANDS[name] = Command(name, help, arguments, fn, tuple(loads))
        return fn

    return deco


def load_modules(names: Iterable[str], *, freeze: bool = False) -> None:
    """Import the modules ``names`` with the cyclic garbage collector paused.

    Loading scipy, matplotlib and pydantic makes hundreds of thousands of long-lived
    objects that the collector would walk again and again while they load. With ``freeze``
    everything alive afterwards goes to the collector's permanent generation
    (:func:`gc.freeze`): later collections, forked workers and the interpreter's exit skip
    it. Frozen objects are never collected: cyclic garbage alive at that moment stays.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        for name in names:
            importlib.import_module(name)
        if freeze:
            gc.freeze()
    finally:
        if enabled:
            gc.enable()


#: Shared output options: progress bar and summary off, or planner decisions on.
QUIET = arg("-q", "--quiet", action="store_true", help="no progress bar and no summary line")
VERBOSE = arg("-v", "--verbose", action="store_true", help="log the planner's decisions to stderr")


def out_dir_arg(help: str) -> Arg:
    """The required ``--out DIR`` argument of a command that writes a folder."""
    return arg("--out", type=Path, required=True, metavar="DIR", help=help)


#: Shared by run and paper: write the HTML report after the run.
REPORT = arg("--report", action="store_true",
             help="also write DIR/report.html (see 'reactionless report')")

#: The output options of the commands that run strategies (run, paper).
RUN_OUTPUT = (REPORT, QUIET, VERBOSE)


class UsageError(Exception):
    """A command line argparse rejects."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are exceptions, reported as one line by :func:`main`."""

    def error(self, message: str):
        """Raise :class:`UsageError` instead of printing usage and exiting."""
        raise UsageError(f"{message} (see '{self.prog} --help')")


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser with every registered command."""
    parser = _Parser(
        prog=PROG,
        description="Plan and simulate reactionless motions of robot arms on free-floating "
        "satellites.",
        epilog="exit codes: 0 success, 1 run failed (outputs written), 2 bad input",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True,
                                parser_class=_Parser)
    for cmd in COMMANDS.values():
        p = sub.add_parser(cmd.name, help=cmd.help, description=cmd.help)
        for a in cmd.arguments:
            p.add_argument(*a.flags, **a.options)
        p.set_defaults(handler=cmd.handler, loads=cmd.loads)
    return parser


def main(argv: list[str] | None = None, *, freeze: bool = True) -> int:
    """Run the ``reactionless`` command with ``argv`` (default ``sys.argv[1:]``).

    The command's modules are loaded first (:func:`load_modules`, with ``freeze``). A caller
    that goes on long after the command and makes much cyclic garbage before it may pass
    ``freeze=False``.

    A SIGINT or SIGTERM ends the command (:mod:`reactionless.interrupts`): the line
    ``reactionless: interrupted`` on stderr, the workers killed, no output half-written,
    exit code 130; once the output is in place, a signal no longer interrupts the command.
    Without ``argv`` (the console script) the process may end with ``os._exit``.

    Returns
    -------
    int
        The exit code (0, 1, 2 or 130; see the module docstring).
    """
    console = argv is None  # the process is this command's: it may end it with os._exit
    with interrupts.handling_signals(hard=console):
        try:
            code = _main(argv, freeze=freeze, console=console)
        except KeyboardInterrupt:  # a signal (interrupts.Interrupted) or Ctrl-C
            return _interrupted(console)
        except Exception:
            # An import under way turns the signal's exception into its own
            # ("ImportError: initialization failed"): after a signal, it is the signal.
            if interrupts.signalled():
                return _interrupted(console)
            raise
        if console:  # the command is over: a signal while Python shuts down is dropped
            interrupts.hold_from_here()
        return code


def _interrupted(console: bool) -> int:
    """End an interrupted command: the workers killed, the line, exit code 130."""
    interrupts.kill_children()
    interrupts.print_line()
    if console:
        os._exit(interrupts.EXIT_INTERRUPTED)
    return interrupts.EXIT_INTERRUPTED


def _main(argv: list[str] | None, *, freeze: bool, console: bool) -> int:
    """:func:`main` inside the signal handlers."""
    started = time.perf_counter() - (_process_age() if console else 0.0)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as exc:
        return _fail(str(exc))
    except SystemExit as exc:  # --help and --version
        return exc.code if isinstance(exc.code, int) else EXIT_OK
    args.started = started
    try:
        load_modules(args.loads, freeze=freeze)
        return _without_warnings(args)
    except ReactionlessError as exc:
        return _fail(str(exc))
    except BrokenPipeError:  # stdout closed early, as by `reactionless models | head -1`
        _silence_stdout()
        return EXIT_OK
    except OSError as exc:
        return _fail(_describe_os_error(exc))


def _process_age() -> float:
    """Seconds since this process started (Linux ``/proc``; 0 where unknown).

    The console script's total wall time then counts the interpreter's start and the
    imports before :func:`main` too.
    """
    try:
        with open("/proc/self/stat") as fh:
            start_ticks = int(fh.read().rsplit(")", 1)[1].split()[19])
        with open("/proc/uptime") as fh:
            uptime = float(fh.read().split()[0])
        return max(0.0, uptime - start_ticks / os.sysconf("SC_CLK_TCK"))
    except (OSError, ValueError, IndexError):
        return 0.0


def _without_warnings(args: argparse.Namespace) -> int:
    """Run the command with Python and numpy warnings kept off the terminal.

    A warning (an overflow inside numpy on absurd input, a library's deprecation) is not
    the command's output: the results and the exit code say what happened. With
    ``--verbose`` each one is logged as one line ``reactionless: warning: ...``.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            return args.handler(args)
        finally:
            if getattr(args, "verbose", False):
                for w in {(w.category.__name__, str(w.message)) for w in caught}:
                    print(f"{PROG}: warning: {w[0]}: {w[1]}", file=sys.stderr)


def _fail(message: str) -> int:
    one_line = " ".join(part.strip() for part in str(message).splitlines() if part.strip())
    print(f"{PROG}: error: {one_line}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's final flush does not fail."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass


def _describe_os_error(exc: OSError) -> str:
    if exc.filename is not None:
        return f"{exc.filename}: {exc.strerror or exc}"
    return str(exc)


# ---------------------------------------------------------------------- terminal helpers
def _stderr_is_terminal() -> bool:
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


@contextmanager
def _progress_bar(desc: str, *, quiet: bool) -> Iterator[Callable[[float, str], None] | None]:
    """Show a tqdm bar on stderr, fed by the yielded ``progress(fraction, message)``.

    Yields None (no hook at all) when ``quiet`` or when stderr is not a terminal.
    """
    if quiet or not _stderr_is_terminal():
        yield None
        return
    from tqdm import tqdm

    with tqdm(total=1000, desc=desc, file=sys.stderr, leave=False,
              bar_format="{desc} {percentage:3.0f}%|{bar}| {elapsed}<{remaining}{postfix}") as bar:

        def progress(fraction: float, message: str = "") -> None:
            target = int(round(1000 * fraction))
            if target > bar.n:
                bar.update(target - bar.n)
            if message:
                bar.set_postfix_str(message, refresh=True)

        yield progress


def _stderr_log(message: str) -> None:
    from tqdm import tqdm

    tqdm.write(f"{PROG}: {message}", file=sys.stderr)


# ---------------------------------------------------------------------- commands
@command(
    "run",
    "run one scenario file and write trajectory.csv, metrics.json and "
    "scenario.resolved.toml",
    arg("scenario", type=Path, metavar="SCENARIO", help="scenario file (TOML)"),
    out_dir_arg("output directory (created; an earlier run's directory is replaced, unless "
                "it holds files the run did not write)"),
    arg("--force", action="store_true",
        help="replace an earlier run's directory even when it holds other files"),
    arg("--animate", action="store_true",
        help="also write DIR/animation.gif (see 'reactionless animate')"),
    *RUN_OUTPUT,
    loads=("reactionless.scenario",),
)
def cmd_run(args: argparse.Namespace) -> int:
    """``reactionless run``: validate everything, run, then write the outputs atomically."""
    from reactionless.scenario import RUN_FOLDER_FILES, Scenario, check_output_dir, write_run

    scenario = Scenario.from_toml(args.scenario)
    # refuse a bad --out before a long run, not after
    check_output_dir(args.out, own=RUN_FOLDER_FILES, force=args.force)
    with _progress_bar(scenario.kind, quiet=args.quiet) as progress:
        result = scenario.run(progress=progress, log=_stderr_log if args.verbose else None)
    out = write_run(result, scenario, args.out, force=args.force)
    if not args.quiet:
        print(_run_summary(result, time.perf_counter() - args.started, out))
    if args.animate:
        _animate(out, quiet=args.quiet)
    if args.report:
        _report(out, quiet=args.quiet)
    return EXIT_RUN_FAILED if result.status == "failed" else EXIT_OK


def _run_summary(result, total_s: float, out: Path) -> str:
    """The one line after a run: status, simulated time, total and simulation wall times.

    ``total_s``: the command's wall time, s; a run cut short by ``simulation.duration``
    says so.
    """
    simulated = float(result.t[-1] - result.t[0]) if len(result.t) else 0.0
    cut = " (truncated by simulation.duration)" if result.info.get("truncated") else ""
    return (f"{result.status}: {simulated:.6g} s simulated{cut}; wall time {total_s:.3g} s "
            f"in total, {result.wall_time_s:.3g} s simulating; outputs in {out}")


@command(
    "models",
    "list the built-in robot models",
    arg("--json", action="store_true", help="print JSON instead of a table"),
)
def cmd_models(args: argparse.Namespace) -> int:
    """``reactionless models``: name, kind, n, m, DOR and description of each built-in."""
    rows = []
    for name in sorted(BUILTIN_MODELS):
        entry, model = BUILTIN_MODELS[name], builtin_model(name)
        rows.append({"name": name, "kind": model.kind, "n": model.n, "m": model.m,
                     "dor": model.degree_of_redundancy, "description": entry.description})
    if args.json:
        print(json.dumps(rows, indent=2))
        return EXIT_OK
    headers = {"name": "NAME", "kind": "KIND", "n": "N", "m": "M", "dor": "DOR",
               "description": "DESCRIPTION"}
    table = [headers] + [{k: str(v) for k, v in row.items()} for row in rows]
    widths = {k: max(len(r[k]) for r in table) for k in headers}
    for r in table:
        cells = [r[k].ljust(widths[k]) if k != "description" else r[k] for k in headers]
        print("  ".join(cells).rstrip())
    return EXIT_OK


@command(
    "paper",
    "reproduce the paper's experiments (HDC, task-space, hybrid) and the GJM baseline, "
    "with figures, metrics, claims and a summary",
    out_dir_arg("output directory (created; an earlier paper output is replaced)"),
    arg("--model", default="paper-planar3", metavar="NAME",
        help="built-in model: paper-planar3 (the paper's robot, default) or satellite-7dof "
        "(the same comparison on the 7-DOF arm, from its documented start/target pair)"),
    arg("--no-figures", action="store_true", help="skip the PNG figures"),
    arg("--primitive-speed", type=float, metavar="RAD_S",
        help="HDC primitive speed |zeta_dot| in rad/s (default 0.4; 0.2 for satellite-7dof)"),
    *RUN_OUTPUT,
    loads=("reactionless.experiments",),
)
def cmd_paper(args: argparse.Namespace) -> int:
    """``reactionless paper``: run the four strategies and write the comparison."""
    from reactionless.experiments import PAPER_SETUPS, run_paper
    from reactionless.scenario import check_output_dir

    if args.model not in PAPER_SETUPS:
        raise ReactionlessError(
            f"--model: no paper experiment for '{args.model}'; available: "
            f"{', '.join(PAPER_SETUPS)}"
        )
    check_output_dir(args.out)
    overrides = {}
    if args.primitive_speed is not None:
        if not args.primitive_speed > 0:
            raise ReactionlessError(
                f"--primitive-speed must be positive, got {args.primitive_speed}")
        overrides["primitive_speed"] = args.primitive_speed
    with _progress_bar("paper", quiet=args.quiet) as progress:
        run = run_paper(args.out, model=args.model, overrides=overrides,
                        figures=not args.no_figures, progress=progress,
                        log=_stderr_log if args.verbose else None)
    if not args.quiet:
        held = [key for key, c in run.claims.items() if c["holds"]]
        print(f"paper ({args.model}): {len(run.results)} runs in {run.wall_time_s:.1f} s; "
              f"claims holding: {len(held)}/{len(run.claims)}; outputs in "
              f"{Path(args.out).resolve()}")
        for key, result in run.results.items():
            print(f"  {key:<11} {result.status:<9} {result.message}")
    if args.report:
        _report(args.out, quiet=args.quiet)
    return EXIT_OK


@command(
    "campaign",
    "run many scenario files on the machine's cores: DIR/NAME/ for each (as 'reactionless "
    "run' writes it), DIR/index.json and DIR/index.csv with every status and key metrics; "
    "a scenario that fails is recorded and the others run on",
    arg("scenarios", type=Path, nargs="+", metavar="SCENARIO", help="scenario files (TOML)"),
    out_dir_arg("campaign directory (created; an earlier campaign's directory is replaced)"),
    arg("--workers", type=int, metavar="N", help="processes (default: one per core)"),
    QUIET,
    loads=("reactionless.experiments",),
)
def cmd_campaign(args: argparse.Namespace) -> int:
    """``reactionless campaign``: independent runs in a process pool, one index."""
    from reactionless.experiments import run_campaign
    from reactionless.scenario import check_output_dir

    if args.workers is not None and args.workers < 1:
        raise ReactionlessError(f"--workers must be at least 1, got {args.workers}")
    check_output_dir(args.out, marker="index.json")
    with _progress_bar("campaign", quiet=args.quiet) as progress:
        done = run_campaign(args.scenarios, args.out, args.workers, progress=progress)
    if not args.quiet:
        print(f"campaign: {len(done.entries)} scenarios on {done.workers} processes in "
              f"{done.wall_time_s:.1f} s; {len(done.failures)} failed; index in "
              f"{Path(args.out).resolve() / 'index.json'}")
        for e in done.entries:
            print(f"  {e.name:<24} {e.status:<9} {e.error}")
    return EXIT_RUN_FAILED if done.failures else EXIT_OK


# ---------------------------------------------------------------------- sweeps
@command(
    "sweep",
    "run the scenarios a sweep file generates (a base scenario and grid, random or Sobol "
    "axes) in chunks, on local processes or a Dask cluster: DIR/chunks/NNNNN.parquet, "
    "DIR/results.parquet; re-running on the same DIR resumes it",
    arg("sweep", type=Path, metavar="SWEEP", help="sweep file (TOML)"),
    out_dir_arg("sweep directory (created; the same sweep's directory is resumed)"),
    arg("--workers", type=int, metavar="N",
        help="local processes, or the workers of --scheduler local (default: one per core)"),
    arg("--scheduler", metavar="ADDRESS",
        help="a Dask scheduler (tcp://HOST:PORT), or 'local' for a Dask LocalCluster"),
    arg("--keep", action="append", default=[], choices=("trajectories",),
        help="trajectories: also write every run's folder into DIR/runs/"),
    QUIET,
    loads=("reactionless.experiments.sweep", "pyarrow.parquet"),
)
def cmd_sweep(args: argparse.Namespace) -> int:
    """``reactionless sweep``: :func:`reactionless.experiments.sweep.run_sweep`."""
    from reactionless.experiments.sweep import run_sweep
    from reactionless.scenario.sweep import Sweep

    if args.workers is not None and args.workers < 1:
        raise ReactionlessError(f"--workers must be at least 1, got {args.workers}")
    sweep = Sweep.from_toml(args.sweep)
    with _runs_bar(sweep.count, quiet=args.quiet) as progress:
        done = run_sweep(sweep, args.out, workers=args.workers, scheduler=args.scheduler,
                         keep=tuple(args.keep), progress=progress)
    if not args.quiet:
        statuses = ", ".join(f"{s} {n}" for s, n in sorted(done.statuses.items()))
        print(f"sweep {sweep.name}: {done.runs} runs in {done.chunks} chunks "
              f"({done.chunks_skipped} already there; the others on {done.where}) in "
              f"{done.wall_time_s:.1f} s; "
              f"{statuses}; results in {done.results}")
    return EXIT_OK


@contextmanager
def _runs_bar(total: int, *, quiet: bool):
    """A tqdm bar of runs done, with failures, errors, rate and ETA.

    Fed by the yielded ``progress(done, total, failures, errors)``; None when quiet or
    when stderr is not a terminal.
    """
    if quiet or not _stderr_is_terminal():
        yield None
        return
    from tqdm import tqdm

    with tqdm(total=total, desc="sweep", unit="run", file=sys.stderr, leave=False,
              smoothing=0.1) as bar:

        first = [True]

        def progress(done: int, _total: int, failures: int, errors: int) -> None:
            if first[0]:  # runs of chunks written before: not in the rate
                first[0] = False
                bar.initial = bar.n = done
            else:
                bar.update(done - bar.n)
            bar.set_postfix_str(f"failures {failures}, errors {errors}", refresh=True)

        yield progress


@command(
    "sweep-report",
    "write DIR/sweep_report.html for a sweep directory: success rate and metric quantiles "
    "against each axis (line plots, heat maps for pairs of axes), the worst runs with "
    "their scenarios to rerun (DIR/worst/RUN.toml)",
    arg("directory", type=Path, metavar="DIR", help="a 'reactionless sweep' output"),
    QUIET,
    loads=("reactionless.report.sweep",),
)
def cmd_sweep_report(args: argparse.Namespace) -> int:
    """``reactionless sweep-report``: :func:`reactionless.report.sweep.write_sweep_report`."""
    from reactionless.report.sweep import write_sweep_report

    path = write_sweep_report(args.directory)
    if not args.quiet:
        print(f"sweep report: {path} ({path.stat().st_size / 1e6:.2g} MB)")
    return EXIT_OK


# ---------------------------------------------------------------------- inspect, animate
def _numbers(text: str) -> list[float]:
    """Parse ``"1,2.5,-3"`` (an argparse ``type``)."""
    try:
        return [float(part) for part in text.split(",") if part.strip()]
    except ValueError:
        message = f"expected numbers separated by commas, got '{text}'"
        raise argparse.ArgumentTypeError(message) from None


def _fixed_joints(text: str) -> dict[str, float]:
    """Parse ``"finger_1,finger_2=0.01"`` into joint positions (an argparse ``type``)."""
    joints = {}
    for part in filter(None, (p.strip() for p in text.split(","))):
        name, _, value = part.partition("=")
        try:
            joints[name.strip()] = float(value) if value.strip() else 0.0
        except ValueError:
            message = f"expected NAME or NAME=POSITION separated by commas, got '{part}'"
            raise argparse.ArgumentTypeError(message) from None
    return joints


@command(
    "inspect",
    "describe a robot model: masses, DOF n, constraints m, redundancy, HDC primitives, "
    "reach, and H~bm, the reaction null space, J_g, H~bh and S at a configuration",
    arg("model", metavar="MODEL", help="a built-in model name or a URDF file"),
    arg("--q", type=_numbers, nargs="+", metavar="Q",
        help="joint angles, rad, separated by commas or spaces (default: zeros, the paper's "
        "start [-1.3, 2.9, 2.6] for paper-planar3); write --q=-1.3,2.9,2.6 when a "
        "comma list starts with a minus sign"),
    arg("--kind", choices=("planar", "spatial"), help="URDF only: base motion (default spatial)"),
    arg("--base-link", metavar="LINK", help="URDF only: the satellite link (default the root)"),
    arg("--end-effector", metavar="FRAME",
        help="URDF only: end-effector link or frame (default the last link of the longest chain)"),
    arg("--allow-massless", action="store_true",
        help="URDF only: accept a moving link without <inertial> (default: an error)"),
    arg("--fixed-joints", metavar="NAME[=POS],...", type=_fixed_joints,
        help="URDF only: joints to freeze (a gripper's fingers, mimic joints), at 0 or at "
        "POS (rad, m for a prismatic joint), separated by commas"),
    arg("--json", action="store_true", help="print one JSON document instead of text"),
    loads=("reactionless.inspection",),
)
def cmd_inspect(args: argparse.Namespace) -> int:
    """``reactionless inspect``: :func:`reactionless.inspection.inspect_model`, printed."""
    from reactionless.inspection import inspect_model, resolve_model

    model = resolve_model(args.model, kind=args.kind, base_link=args.base_link,
                          end_effector=args.end_effector, allow_massless=args.allow_massless,
                          fixed_joints=args.fixed_joints)
    q = None if args.q is None else [x for group in args.q for x in group]
    summary = inspect_model(model, q)
    print(json.dumps(summary.to_dict(), indent=2) if args.json else summary.to_text())
    return EXIT_OK


@command(
    "animate",
    "render a run directory as DIR/animation.gif (and DIR/animation.mp4 when ffmpeg is on "
    "PATH): satellite, arm, end-effector trail, target and a readout of time, base attitude "
    "and base angular velocity",
    arg("run_dir", type=Path, metavar="DIR", help="a run directory ('reactionless run --out')"),
    arg("--vs", type=Path, metavar="OTHER_DIR",
        help="a second run, drawn beside the first on the same time axis, into "
        "DIR/animation-vs-OTHER.gif"),
    arg("--format", choices=("auto", "gif", "mp4"), default="auto",
        help="auto (default): a GIF, and an MP4 too when ffmpeg is on PATH; mp4 needs ffmpeg"),
    # Defaults are those of reactionless.plots.animation (not imported here: no matplotlib
    # at start-up).
    arg("--fps", type=float, metavar="F", help="frames per second of playback (default 15)"),
    arg("--speed", type=float, metavar="X",
        help="simulated seconds per second of playback (default 1: real time)"),
    arg("--max-frames", type=int, metavar="N",
        help="at most N frames; a longer run plays at a lower frame rate (default 301)"),
    arg("--base-size", type=float, metavar="M",
        help="side of the drawn satellite, m (default twice the distance from the base CoM "
        "to the arm mount: 1 m for paper-planar3)"),
    QUIET,
    loads=("reactionless.scenario", "reactionless.plots"),
)
def cmd_animate(args: argparse.Namespace) -> int:
    """``reactionless animate``: :func:`reactionless.scenario.animate_runs`."""
    _animate(args.run_dir, vs=args.vs, formats=args.format, fps=args.fps, speed=args.speed,
             max_frames=args.max_frames, base_size=args.base_size, quiet=args.quiet)
    return EXIT_OK


def _animate(run_dir: Path, *, quiet: bool, **options) -> None:
    """Render ``run_dir`` with a progress bar; print what was written unless ``quiet``."""
    from reactionless.scenario import animate_runs

    with _progress_bar("animate", quiet=quiet) as progress:
        done = animate_runs(run_dir, progress=progress, **options)
    if quiet:
        return
    for warning in done.warnings:
        print(f"{PROG}: warning: {warning}", file=sys.stderr)
    for path in done.files:
        size = path.stat().st_size / 1e6
        print(f"animation: {path} ({done.frames} frames, {done.playback_s:.3g} s, {size:.2g} MB)")


# ---------------------------------------------------------------------- report
@command(
    "report",
    "write DIR/report.html: one self-contained page (no network, no JavaScript) with the "
    "scenario, provenance, metrics, figures and animation of a run directory, or the "
    "claims, summary and figures of a paper output",
    arg("directory", type=Path, metavar="DIR", help="a 'reactionless run' or 'paper' output"),
    QUIET,
    loads=("reactionless.report",),
)
def cmd_report(args: argparse.Namespace) -> int:
    """``reactionless report``: :func:`reactionless.report.write_report`."""
    _report(args.directory, quiet=args.quiet)
    return EXIT_OK


def _report(directory: Path, *, quiet: bool) -> None:
    """Write ``directory/report.html``; print its path unless ``quiet``."""
    from reactionless.report import write_report

    path = write_report(directory)
    if not quiet:
        print(f"report: {path} ({path.stat().st_size / 1e6:.2g} MB)")
