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
