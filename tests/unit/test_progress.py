"""One progress bar for every command, shown on a terminal only (issue 11)."""

from __future__ import annotations

import io

from quad_vtol.cli.progress import ProgressBar

from ..conftest import ROOT


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_no_bar_and_no_callback_off_a_terminal():
    stream = io.StringIO()
    with ProgressBar(30.0, "sim s", decimals=1, stream=stream) as bar:
        assert not bar.shown and bar.to is None
        bar.advance()
        bar.note("ignored")
    assert stream.getvalue() == ""


def test_a_bar_on_a_terminal_counts_to_the_total_and_goes_away():
    stream = _Terminal()
    with ProgressBar(2.0, "sim s", decimals=1, stream=stream) as bar:
        assert bar.shown and bar.to is not None
        assert "0.0/2.0 sim s" in stream.getvalue()
        bar.to(1.5)
        assert bar.done == 1.5
        bar.advance(0.5)
        assert bar.done == 2.0
        callback = bar.to
    assert not bar.shown and bar.to is None
    callback(2.0)  # a late call after close is harmless


def test_a_disabled_bar_never_shows_even_on_a_terminal():
    with ProgressBar(10, "frame", stream=_Terminal(), enabled=False) as bar:
        assert bar.to is None


def test_tqdm_is_used_in_one_module_only():
    users = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "quad_vtol").rglob("*.py")
                   if "tqdm" in p.read_text())
    assert users == ["quad_vtol/cli/progress.py"]


def test_to_moves_the_bar_to_an_absolute_amount():
    """``to(done)`` sets the units done (the simulated time reached), not an increment."""
    with ProgressBar(3.0, "sim s", decimals=1, stream=_Terminal()) as bar:
        bar.to(0.5)
        bar.to(1.25)
        assert bar.done == 1.25
        bar.to(1.25)
        assert bar.done == 1.25


def test_the_total_is_shown_with_its_decimals():
    stream = _Terminal()
    with ProgressBar(2.5, "sim s", decimals=1, stream=stream):
        assert "0.0/2.5 sim s" in stream.getvalue()


def test_the_bar_is_cleared_from_the_terminal_when_it_closes():
    """The line the bar used is blanked and the cursor left at its start, so what the command
    prints next starts on a clean line (the bar does not stay behind)."""
    stream = _Terminal()
    with ProgressBar(2.0, "frame", stream=stream) as bar:
        bar.advance(2)
    last = stream.getvalue().rsplit("\r", 2)
    assert last[-1] == "" and last[-2].strip() == ""


def test_nothing_done_without_a_bar():
    with ProgressBar(2.0, "frame", stream=io.StringIO()) as bar:
        bar.advance(1)
        assert bar.done == 0.0


def test_a_closed_stream_shows_no_bar():
    stream = io.StringIO()
    stream.close()
    with ProgressBar(2.0, "frame", stream=stream) as bar:
        assert not bar.shown and bar.to is None


def test_a_note_is_drawn_after_the_bar():
    """note() text (the sweep's "not completed: N") appears on the bar's line (the format
    had no postfix field: it was never drawn)."""
    stream = _Terminal()
    with ProgressBar(4, "run", stream=stream) as bar:
        bar.advance()
        bar.note("not completed: 2")
        bar._bar.refresh()
        assert "not completed: 2" in stream.getvalue()
