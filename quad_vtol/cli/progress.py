"""The one progress bar of the ``quad-vtol`` commands: a tqdm bar on a terminal, nothing
otherwise (a pipe, a file, CI), so output that is captured stays free of carriage returns.

Use it as a context manager; ``bar.to`` is the callback the library takes, and is ``None``
when no bar shows, so the library skips the call altogether::

    with ProgressBar(30.0, "sim s") as bar:
        run_scenario(scenario, out, progress=bar.to)
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import IO, Any


class ProgressBar:
    """A bar of ``total`` units on ``stream`` (default stderr) when it is a terminal.

    Args:
        total: the amount of work, in ``unit`` (simulated seconds, frames, runs).
        unit: what is counted, shown after the numbers (``"sim s"``, ``"frame"``, ``"run"``).
        decimals: decimals of the numbers shown (1 for seconds, 0 for counts).
        stream: where the bar is drawn; default ``sys.stderr``.
        enabled: False: never a bar (work with nothing to count).
    """

    def __init__(self, total: float, unit: str, *, decimals: int = 0,
                 stream: IO[str] | None = None, enabled: bool = True) -> None:
        self.stream = sys.stderr if stream is None else stream
        self.shown = enabled and _is_terminal(self.stream)
        self._bar: Any = None
        if self.shown:
            from tqdm import tqdm

            numbers = f"{{n:.{decimals}f}}/{{total:.{decimals}f}} {unit}"
            self._bar = tqdm(total=round(total, 3), unit=unit, leave=False,
                             dynamic_ncols=True, file=self.stream,
                             bar_format="{l_bar}{bar}| " + numbers
                             + " [{elapsed}<{remaining}{postfix}]")   # postfix: note()

    @property
    def to(self) -> Callable[[float], None] | None:
        """``to(done)``: the bar moves to ``done`` units; None when no bar shows."""
        return self._to if self.shown else None


    @property
    def done(self) -> float:
        """Units done so far (0 when no bar shows)."""
        return float(self._bar.n) if self._bar is not None else 0.0

    def note(self, text: str) -> None:
        """Show ``text`` after the bar (e.g. ``not completed: 2``)."""
        if self._bar is not None:
            self._bar.set_postfix_str(text, refresh=False)

    def _to(self, done: float) -> None:
        if self._bar is not None:
            self._bar.update(round(done - self._bar.n, 3))

    def advance(self, units: float = 1) -> None:
        """Move the bar on by ``units`` (e.g. one finished sweep run)."""
        if self._bar is not None:
            self._bar.update(units)

    def close(self) -> None:
        """Remove the bar from the terminal (idempotent)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
            self.shown = False

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _is_terminal(stream: IO[str]) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False
