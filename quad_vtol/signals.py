"""Signals held off while something must be written whole: :func:`signals_deferred`."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import Any


@contextlib.contextmanager
def signals_deferred() -> Iterator[None]:
    """Within the block SIGINT and SIGTERM are noted, not acted on; the first one noted is
    acted on when the block ends (its handler from before the block is called).

    The handlers are swapped, not the signal mask blocked: a process-directed signal goes to
    any thread that does not block it (a pool's or a progress bar's), and Python then runs
    its handler in the main thread all the same. Outside the main thread: no effect."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    noted: list[int] = []

    def note(signum: int, frame: Any) -> None:
        noted.append(signum)

    previous = {s: signal.signal(s, note) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        if noted:
            handler = previous[noted[0]]
            if callable(handler):
                handler(noted[0], None)
            elif handler == signal.SIG_DFL:
                signal.raise_signal(noted[0])


@contextlib.contextmanager
def sigint_blocked() -> Iterator[None]:
    """SIGINT blocked in this thread's signal mask within the block, so that every process
    started from this thread meanwhile begins with SIGINT blocked: a mask, unlike a Python
    handler, is kept across ``exec``. A spawned worker is then deaf to Ctrl-C from its first
    instruction until it ignores the signal itself (:func:`ignore_sigint`), where a Ctrl-C
    during its start-up (Python's ``site``, the imports: about a second) used to end it with
    a traceback. CPython starts its resource tracker the same way (bpo-33613).

    Nothing is lost in this process: a process-directed SIGINT goes to a thread that does
    not block it, or waits until the block ends and is acted on then. Where there are no
    signal masks (Windows) or outside the main thread: no effect."""
    if (not hasattr(signal, "pthread_sigmask")
            or threading.current_thread() is not threading.main_thread()):
        yield
        return
    before = signal.pthread_sigmask(signal.SIG_BLOCK, [])     # the mask as it is
    try:  # a handler that raises as the mask is set (they run then) still unblocks it
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        yield
    finally:
        if signal.SIGINT not in before:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def ignore_sigint() -> None:
    """In a worker started within :func:`sigint_blocked`: ignore SIGINT, then unblock it (a
    Ctrl-C that came while it was blocked is pending, and is dropped as ignored). The parent
    alone acts on Ctrl-C, which a terminal sends to the whole process group."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
