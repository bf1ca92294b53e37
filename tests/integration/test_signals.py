"""Signals and exit codes in every command: SIGINT and SIGTERM end a command with 130 and
no traceback, from the first instant of start-up on; EPIPE on stdout is a normal end (0)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from quad_vtol.cli.main import main

from ..conftest import ROOT, SCENARIOS

#: The console script's body, with a line on stdout once ``main`` is about to be called (the
#: interpreter's own start-up, before ``main``, is outside the command's reach).
LAUNCH = ("import sys; from quad_vtol.cli import main; print('ready', flush=True); "
          "sys.exit(main())")


def launch(*argv: str, cwd: Path = ROOT, session: bool = False) -> subprocess.Popen:
    """Start ``quad-vtol ARGV`` and wait until ``main`` is about to run."""
    proc = subprocess.Popen([sys.executable, "-c", LAUNCH, *argv], cwd=cwd, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=session)
    assert proc.stdout is not None and proc.stdout.readline() == "ready\n"
    return proc


@pytest.mark.parametrize("delay", [0.02, 0.08, 0.15, 0.3])
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_start_up_exits_130_without_a_traceback(tmp_path, signum, delay):
    proc = launch("run", str(SCENARIOS / "case2_vtol.toml"), "--duration", "5",
                  "--out", str(tmp_path / "early.mcap"))
    time.sleep(delay)
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert "interrupted" in out + err  # start-up: "quad-vtol: interrupted"; flying: the run's


def test_sigterm_during_a_run_finishes_the_log_and_exits_130(tmp_path):
    from quad_vtol.log import read_log

    out = tmp_path / "term.mcap"
    proc = launch("run", str(SCENARIOS / "case2_vtol.toml"), "--duration", "300",
                  "--out", str(out))
    time.sleep(1.5)
    proc.send_signal(signal.SIGTERM)
    stdout, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert "interrupted" in stdout and "Traceback" not in err
    log = read_log(out)
    assert log.complete and log.summary["status"] == "interrupted"
    assert 0 < len(log.topics["/quad/state"]["t"]) < 300_000


def test_inspect_into_a_closed_pipe_exits_0_without_a_traceback(tmp_path):
    log = tmp_path / "good.mcap"
    assert main(["run", str(SCENARIOS / "case2_vtol.toml"), "--duration", "0.2",
                 "--out", str(log)]) == 0
    for _ in range(3):  # the reader is gone before anything is written
        read, write = os.pipe()
        os.close(read)
        proc = subprocess.run([sys.executable, "-m", "quad_vtol.cli", "inspect", str(log)],
                              cwd=ROOT,
                              stdout=write, stderr=subprocess.PIPE, text=True, timeout=30)
        os.close(write)
        assert proc.returncode == 0, proc.stderr
        assert "Traceback" not in proc.stderr and "BrokenPipe" not in proc.stderr


def test_ctrl_c_in_compare_stops_it_and_keeps_what_was_compared(tmp_path):
    out = tmp_path / "cmp"
    proc = launch("compare", str(SCENARIOS / "case2_vtol.toml"), "--duration", "10",
                  "--out", str(out))
    time.sleep(2.5)
    proc.send_signal(signal.SIGINT)
    t0 = time.monotonic()
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert time.monotonic() - t0 < 3.0
    assert "Traceback" not in err
    report = json.loads((out / "report.json").read_text())
    assert report["interrupted"] is True
    assert "interrupted" in report["status"].values() or any(
        row.get("status") == "interrupted" for row in report.get("attribution", []))
