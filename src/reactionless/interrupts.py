"""Ending a command on SIGINT or SIGTERM: one line, exit 130, no worker left, nothing half-written.

:func:`handling_signals` installs the handlers for the duration of a command:

* the first signal kills this process's children at once (the process-pool workers, which
  ignore SIGINT themselves: see :func:`_in_child`) and raises :class:`Interrupted` in the
  main thread; the code unwinds as for any error, so every
  :func:`~reactionless.scenario.output.atomic_directory` removes its temporary folder and
  the output folder stays as it was;
* a second signal, or the unwinding taking longer than :data:`GRACE_S`, ends the process
  straight away (``hard`` mode only: the console script, never a caller's process): the
  children killed again, the temporary folders still pending removed, the line printed,
  ``os._exit(130)``.

The caller prints :data:`INTERRUPTED_LINE` and exits with :data:`EXIT_INTERRUPTED`
(:func:`reactionless.cli.main`).

Once the command's output is complete (:func:`hold_from_here`, called as the output folder
is moved into place, and by the console script when its command is over) a signal no
longer interrupts it: the command ends with its own exit code. A caller's process gets the
signal once the block has ended; the console script's process, which ends then, ignores
it (so a signal while Python shuts down cannot kill it half-way either).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

#: The one line an interrupted command prints on stderr.
INTERRUPTED_LINE = "reactionless: interrupted"
#: The exit code of an interrupted command (128 + SIGINT, as shells report Ctrl-C).
EXIT_INTERRUPTED = 130
#: Seconds the unwinding may take after the first signal before the process ends anyway.
GRACE_S = 1.5

SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: Seconds after which a signal whose exception a finaliser swallowed is sent again.
RESEND_S = 0.05

_state = {"active": False, "hard": False, "count": 0, "printed": False, "held": False,
          "signum": signal.SIGINT}
_lock = threading.Lock()
#: The signals that arrived after :func:`hold_from_here`, raised again after the block.
_held: list[int] = []


class Interrupted(KeyboardInterrupt):
    """Raised in the main thread by the first SIGINT or SIGTERM of a command.

    A :class:`KeyboardInterrupt`, so that ``except Exception`` blocks (a campaign recording
    a failed scenario) let it through.
    """


def child_pids(parent: int | None = None) -> list[int]:
    """The ids of the live child processes of ``parent`` (default: this process).

    Read from Linux's ``/proc``; elsewhere the children :mod:`multiprocessing` started.
    """
    parent = os.getpid() if parent is None else parent
    try:
        names = os.listdir("/proc")
    except OSError:
        import multiprocessing

        return [p.pid for p in multiprocessing.active_children() if p.pid]
    out = []
    for name in names:
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/stat") as fh:
                fields = fh.read().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if int(fields[1]) == parent and fields[0] != "Z":
            out.append(int(name))
    return out


def kill_children() -> None:
    """SIGKILL every child of this process and, first, their own children."""
    for pid in child_pids():
        for grandchild in child_pids(pid):
            _kill(grandchild)
        _kill(pid)


def signalled() -> bool:
    """Whether a signal arrived in the current (or last) :func:`handling_signals` block.

    An extension module being imported when :class:`Interrupted` is raised may turn it
    into another exception (``ImportError: initialization failed``); the caller treats
    any exception after a signal as the interruption.
    """
    return _state["count"] > 0


def print_line() -> None:
    """Write :data:`INTERRUPTED_LINE` to stderr, once per command."""
    with _lock:
        if _state["printed"]:
            return
        _state["printed"] = True
    try:
        sys.stdout.flush()
    except (OSError, ValueError):
        pass
    try:
        os.write(2, (INTERRUPTED_LINE + "\n").encode())
    except OSError:
        pass


def hard_exit() -> None:
    """End the process now: children killed, pending temporary folders removed, the line."""
    kill_children()
    output = sys.modules.get("reactionless.scenario.output")
    if output is not None:
        output.discard_pending()
    print_line()
    os._exit(EXIT_INTERRUPTED)


@contextmanager
def handling_signals(*, hard: bool = False) -> Iterator[None]:
    """Handle SIGINT and SIGTERM as described in the module docstring, within the block.

    ``hard``: the process may be ended with ``os._exit`` (a second signal, or unwinding
    longer than :data:`GRACE_S`). Outside the main thread nothing is installed. The
    previous handlers come back when the block ends.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {sig: signal.getsignal(sig) for sig in SIGNALS}
    _state.update(active=True, hard=hard, count=0, printed=False, held=False)
    _held.clear()
    for sig in SIGNALS:
        signal.signal(sig, _on_signal)
    previous_hook = sys.unraisablehook
    sys.unraisablehook = _unraisable(previous_hook)
    try:
        yield
    finally:
        sys.unraisablehook = previous_hook
        _state["active"] = False
        if not (hard and _state["held"]):  # the console script's ending process ignores them
            for sig, handler in previous.items():
                signal.signal(sig, handler)
        pending, _held[:] = list(_held), []
        for sig in pending:  # a caller's process: the held signal arrives now
            signal.raise_signal(sig)


def hold_from_here() -> None:
    """From here to the end of the :func:`handling_signals` block, a signal interrupts nothing.

    Called where the command's output becomes complete: from there on, it ends as a
    command that succeeded. In a caller's process the signal is raised again once the
    block has restored the caller's handlers; the console script's process ignores it
    from here to its exit (a Python handler would be reset to the default, which kills,
    while Python shuts down). Does nothing outside such a block or the main thread.
    """
    if not _state["active"] or threading.current_thread() is not threading.main_thread():
        return
    _state["held"] = True
    if _state["hard"]:
        for sig in SIGNALS:
            signal.signal(sig, signal.SIG_IGN)


def is_console_script(argv0: str) -> bool:
    """Whether ``argv0`` (``sys.argv[0]``) is the ``reactionless`` console script."""
    return os.path.basename(argv0) == "reactionless"


def exit_on_signal() -> None:
    """Until :func:`handling_signals`: a signal ends the process at once (:func:`hard_exit`).

    For the console script while its modules load: nothing is written yet, so there is
    nothing to unwind.
    """
    if threading.current_thread() is threading.main_thread():
        for sig in SIGNALS:
            signal.signal(sig, lambda signum, frame: hard_exit())


def _unraisable(previous):
    """An ``sys.unraisablehook`` for :func:`handling_signals`' block.

    Python runs a signal's handler between any two bytecodes, also in a ``__del__`` or a
    weak reference's callback (the import system's module locks have one), where the
    raised :class:`Interrupted` cannot propagate: Python would print "Exception ignored in
    ..." and carry on. Here it ends the process instead (``hard``), or has the signal sent
    again (from another thread, once the hook has returned) so that it is raised where it
    can propagate. Other exceptions go to ``previous``.
    """

    def hook(unraisable) -> None:
        if isinstance(unraisable.exc_value, Interrupted) and _state["active"]:
            if _state["hard"]:
                hard_exit()
            _state["count"] = 0  # the signal sent again is the first one
            # from another thread, once the hook has returned (raised in it, it would be
            # ignored again)
            resend = threading.Timer(RESEND_S, os.kill, (os.getpid(), _state["signum"]))
            resend.daemon = True
            resend.start()
            return
        previous(unraisable)

    return hook


def _on_signal(signum, frame) -> None:
    """The handler: kill the children; raise :class:`Interrupted` the first time.

    After :func:`hold_from_here`, only note the signal for later.
    """
    if _state["held"]:
        _held.append(signum)
        return
    _state["count"] += 1
    _state["signum"] = signum
    kill_children()
    if _state["count"] == 1:
        if _state["hard"]:
            timer = threading.Timer(GRACE_S, hard_exit)
            timer.daemon = True
            timer.start()
        raise Interrupted()
    if _state["hard"]:
        hard_exit()


def _in_child() -> None:
    """In a forked worker: SIGINT ignored (the parent ends it), SIGTERM at its default."""
    _held.clear()
    if _state["active"]:
        _state.update(active=False, hard=False, held=False)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _kill(pid: int) -> None:
    try:
        os.kill(pid, signal.SIGKILL)
    except OSError:
        pass


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_in_child)
