"""The ``quad-vtol`` console script: SIGINT and SIGTERM handled before anything is imported.

The command's own handlers (:func:`quad_vtol.cli.main.interrupt_on_signals`) are installed
when :func:`main` starts; importing the command line takes a few tens of milliseconds
before that. A signal in that window would stop the import with a KeyboardInterrupt
traceback (SIGINT) or end the process with 143 (SIGTERM). This module, the console script's
entry point, first installs handlers that end such a start-up as the command ends any
interrupt: one line, exit 130 (nothing has been done that could need finishing). Only the
interpreter's own start-up is left outside. After the command, :func:`main` ignores both
signals for the interpreter's shutdown. Importing :mod:`quad_vtol.cli` (tests, library use)
does not install them.
"""

from __future__ import annotations

import os
import signal
import sys

#: Exit status of an interrupted command (128 + SIGINT), as quad_vtol.cli.main's.
EXIT_INTERRUPTED = 130


def _interrupted_in_start_up(signum: int, frame: object) -> None:
    """End the process at once: the command has not started, so nothing is lost."""
    try:
        sys.stderr.write("quad-vtol: interrupted\n")
        sys.stderr.flush()
    finally:
        os._exit(EXIT_INTERRUPTED)


def _spawned_child() -> bool:
    """Whether this process is a multiprocessing child (a pool's or a Dask worker), which
    runs the console script again as ``__mp_main__`` when it starts. In the command itself
    multiprocessing is not yet imported here."""
    mp = sys.modules.get("multiprocessing")
    return mp is not None and mp.current_process().name != "MainProcess"


if _spawned_child():
    # Ctrl-C in a terminal reaches the whole process group, a worker still starting too
    # (its imports would end in a KeyboardInterrupt traceback): the command alone answers
    # it and stops its workers (SIGTERM, left at its default: the worker just ends).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # A worker flies and never renders: without this, importing mujoco imports glfw, whose
    # library search runs a version-check subprocess that prints a BrokenPipeError
    # traceback when the pool stops the worker under it.
    os.environ.setdefault("MUJOCO_GL", "disable")
else:
    if signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:   # nohup, cmd &: stays ignored
        signal.signal(signal.SIGINT, _interrupted_in_start_up)
    signal.signal(signal.SIGTERM, _interrupted_in_start_up)

from quad_vtol.cli.main import main as _command  # noqa: E402  (after the handlers, by design)


def main(argv: list[str] | None = None) -> int:
    """Run the command; once it has ended, SIGINT and SIGTERM are ignored, so that one
    landing while the interpreter shuts down (which resets a Python handler to the default
    action: a SIGTERM ended the process with 143 after the command had finished and printed
    its result) leaves the command's own exit code. Ignored, not blocked: a process-wide
    disposition (any thread may receive the signal, e.g. a BLAS worker), and one the
    interpreter's finalisation keeps."""
    try:
        return _command(argv)
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)


__all__ = ["main"]
