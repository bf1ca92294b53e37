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
