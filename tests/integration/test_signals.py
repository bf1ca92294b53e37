"""Signals and exit codes in every command: SIGINT and SIGTERM end a command with 130 and
no traceback, from the first instant of start-up on; EPIPE on stdout ends a command quietly
with its own code."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from quad_vtol.cli.main import main
from quad_vtol.scenario.params import load_scenario

from ..conftest import ROOT, SCENARIOS, mp4_head

#: The console script's body (its entry point, quad_vtol.console), with a line on stdout
#: once ``main`` is about to be called (the interpreter's own start-up, before the entry
#: point is imported, is outside the command's reach).
LAUNCH = ("import sys; from quad_vtol.console import main; print('ready', flush=True); "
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


#: The console script's start-up with a signal sent to itself while the command line is
#: being imported (an import hook sends it as ``quad_vtol.cli.main`` is looked up).
SIGNAL_IN_THE_IMPORT = (
    "import os, signal, sys\n"
    "class Hook:\n"
    "    def find_spec(self, name, path, target=None):\n"
    "        if name == 'quad_vtol.cli.main':\n"
    "            os.kill(os.getpid(), signal.{signal})\n"
    "        return None\n"
    "sys.meta_path.insert(0, Hook())\n"
    "from {entry} import main\n"
    "sys.exit(main(['inspect', 'nothing.mcap']))\n")


@pytest.mark.parametrize("signum", ["SIGINT", "SIGTERM"])
def test_a_signal_while_the_console_script_imports_the_cli_exits_130_in_one_line(signum):
    """The window before main() installs its handlers: the console script's entry point
    (pyproject's quad-vtol = quad_vtol.console:main) installs its own first. Through
    quad_vtol.cli, as the script was, SIGINT there was a KeyboardInterrupt traceback and
    SIGTERM exit 143."""
    code = SIGNAL_IN_THE_IMPORT.format(signal=signum, entry="quad_vtol.console")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT, timeout=60)
    assert proc.returncode == 130, (proc.returncode, proc.stderr)
    assert proc.stderr == "quad-vtol: interrupted\n"
    import tomllib
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts["quad-vtol"] == "quad_vtol.console:main"


@pytest.mark.parametrize("flags", [["-m", "quad_vtol.cli"], ["-Bm", "quad_vtol.cli"],
                                   ["-mquad_vtol.cli"]])
@pytest.mark.parametrize("signum", ["SIGINT", "SIGTERM"])
def test_a_signal_while_python_m_imports_the_cli_exits_130_in_one_line(tmp_path, signum, flags):
    """``python -m quad_vtol.cli`` imports the package before its __main__ runs: the package
    installs the console script's handlers before the command line's imports (a signal there
    was a KeyboardInterrupt traceback or exit 143: found by an adversarial review). The
    import hook is a sitecustomize, so that this is the real ``-m`` start-up."""
    hook = SIGNAL_IN_THE_IMPORT.format(signal=signum, entry="quad_vtol.console")
    (tmp_path / "sitecustomize.py").write_text(hook.split("from {entry}".format(
        entry="quad_vtol.console"))[0])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(tmp_path), str(ROOT), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, *flags, "inspect", "nothing.mcap"],
                          capture_output=True, text=True, cwd=ROOT, timeout=60, env=env)
    assert proc.returncode == 130, (proc.returncode, proc.stderr)
    assert proc.stderr == "quad-vtol: interrupted\n"


def _cli_import_effects() -> tuple[str, str | None]:
    import quad_vtol.cli  # noqa: F401

    return repr(signal.getsignal(signal.SIGINT)), os.environ.get("MUJOCO_GL")


def test_importing_the_cli_in_a_library_users_worker_changes_nothing():
    """Only ``python -m quad_vtol.cli`` installs the console script's handling from the
    package: a user's spawned worker that imports quad_vtol.cli keeps its Ctrl-C and its
    MUJOCO_GL (a review found both changed, SIGINT ignored and MUJOCO_GL=disable)."""
    import concurrent.futures as cf
    import multiprocessing

    with cf.ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        handler, gl = pool.submit(_cli_import_effects).result(timeout=120)
    assert "default_int_handler" in handler and gl == os.environ.get("MUJOCO_GL")


def _signal_a_long_run(out: Path, signum: int, cwd: Path = ROOT) -> tuple[str, str]:
    """Start a 300 s Case 2 run logging to ``out`` (from ``cwd``), send ``signum`` 1.5 s in;
    it must exit 130. Returns its (stdout, stderr)."""
    proc = launch("run", str(SCENARIOS / "case2_vtol.toml"), "--duration", "300",
                  "--out", str(out), cwd=cwd)
    time.sleep(1.5)
    proc.send_signal(signum)
    stdout, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    return stdout, err


def test_sigterm_during_a_run_finishes_the_log_and_exits_130(tmp_path):
    from quad_vtol.log import read_log

    out = tmp_path / "term.mcap"
    stdout, err = _signal_a_long_run(out, signal.SIGTERM)
    assert "interrupted (Ctrl-C or SIGTERM)" in stdout and "Traceback" not in err
    assert "by the user" not in stdout          # no user pressed anything
    log = read_log(out)
    assert log.complete and log.summary["status"] == "interrupted"
    assert log.summary["reason"] == "Ctrl-C or SIGTERM"
    assert 0 < len(log.topics["/quad/state"]["t"]) < 300_000


def test_an_interrupted_run_keeps_an_earlier_log_at_its_path(tmp_path):
    """A finished log at --out is a previous result: a rerun cut short by a signal keeps
    its own (readable, "interrupted") log beside it as s.interrupted.mcap and leaves the
    earlier one byte for byte (before, the cut-short run replaced a completed log)."""
    from quad_vtol.log import read_log

    out = tmp_path / "s.mcap"
    assert main(["run", str(SCENARIOS / "case2_vtol.toml"), "--duration", "0.2",
                 "--out", str(out)]) == 0
    before = out.read_bytes()
    stdout, _ = _signal_a_long_run(Path("s.mcap"), signal.SIGINT, cwd=tmp_path)
    kept = tmp_path / "s.interrupted.mcap"
    assert out.read_bytes() == before
    assert read_log(kept).complete and read_log(kept).summary["status"] == "interrupted"
    # named as the user named --out (relative here), not as an absolute path
    assert "log: s.interrupted.mcap (s.mcap kept as it was)" in stdout, stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.interrupted.mcap", "s.mcap"]


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_while_the_log_is_being_finished_still_gives_the_log_its_name(
        tmp_path, monkeypatch, signum):
    """A signal that lands as the finished log is flushed and renamed (a few ms at the end
    of every run) is acted on after the rename: RUN.mcap exists and is whole, no partial is
    left, exit 130 (it used to leave only the .partial)."""
    from quad_vtol.log import read_log, writer
    from quad_vtol.sim import logged_run

    monkeypatch.setattr(logged_run, "_terminated", False)   # SIGTERM marks the process
    commit = writer._commit_output                 # the name the writer calls

    def signalled(*args, **kwargs):
        os.kill(os.getpid(), signum)
        return commit(*args, **kwargs)

    monkeypatch.setattr(writer, "_commit_output", signalled)
    out = tmp_path / "a.mcap"
    assert main(["run", str(SCENARIOS / "case2_vtol.toml"), "--duration", "0.2",
                 "--out", str(out)]) == 130
    assert read_log(out).complete and read_log(out).summary["status"] == "completed"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.mcap"]


def test_a_signal_after_the_command_has_ended_leaves_its_exit_code(tmp_path):
    """The console script ignores SIGINT and SIGTERM once the command has ended: one that
    lands while the interpreter shuts down (default actions restored: it ended the process
    with 143 after the command had printed its result) no longer changes the exit code."""
    log = tmp_path / "good.mcap"
    assert main(["run", str(SCENARIOS / "case2_vtol.toml"), "--duration", "0.2",
                 "--out", str(log)]) == 0
    code = ("import os, signal, sys\nfrom quad_vtol.console import main\n"
            f"status = main(['inspect', {str(log)!r}])\n"
            "os.kill(os.getpid(), signal.SIGTERM)\nos.kill(os.getpid(), signal.SIGINT)\n"
            "sys.exit(status)\n")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "duration" in proc.stdout and "interrupted" not in proc.stderr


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


def test_a_diverged_run_into_a_closed_pipe_keeps_its_exit_code_1():
    """Case 2 on real rotors tips over at 5.7 s (README): exit 1, also when the reader of
    stdout is gone before the summary is printed (``| head`` under pipefail)."""
    read, write = os.pipe()
    os.close(read)
    proc = subprocess.run([sys.executable, "-m", "quad_vtol.cli", "run",
                           str(SCENARIOS / "case2_vtol.toml"), "--no-log", "--duration", "7",
                           "--set", "vehicle.rotor='real'"], cwd=ROOT, stdout=write,
                          stderr=subprocess.PIPE, text=True, timeout=60)
    os.close(write)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr and "BrokenPipe" not in proc.stderr


def test_every_command_into_a_closed_pipe_keeps_its_exit_code(tmp_path):
    """compare whose MuJoCo flight diverges exits 1 also when stdout is gone (every command's
    own code is kept on EPIPE, not only run's)."""
    read, write = os.pipe()
    os.close(read)
    proc = subprocess.run([sys.executable, "-m", "quad_vtol.cli", "compare",
                           str(SCENARIOS / "case2_vtol.toml"), "--out", str(tmp_path / "c"),
                           "--duration", "7", "--no-attribution", "--set",
                           "vehicle.rotor='real'"], cwd=ROOT, stdout=write,
                          stderr=subprocess.PIPE, text=True, timeout=120)
    os.close(write)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr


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
    assert report["interrupted"] is True  # the signal may land in a run or between two


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_while_render_flies_its_scenario_draws_nothing_and_keeps_the_video(
        tmp_path, signum):
    """Interrupted in the flight before any frame: exit 130 at once, the earlier video at
    --out byte for byte as it was, no partial video (it used to render the part flown and
    replace the video with it)."""
    video = tmp_path / "keep.mp4"
    earlier = mp4_head() + bytes(range(256))   # the head of a video quad_vtol encoded
    video.write_bytes(earlier)
    proc = launch("render", str(SCENARIOS / "case2_vtol.toml"), "--duration", "300",
                  "--out", str(video), "--width", "64", "--height", "48")
    time.sleep(2.0)
    proc.send_signal(signum)
    t0 = time.monotonic()
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert time.monotonic() - t0 < 3.0
    assert "no frame written" in err and "Traceback" not in err
    assert video.read_bytes() == earlier
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.mp4"]


# ----------------------------------------------------------------------------- sweeps
#: Two short members (0, 1), then two long ones (2, 3) that are still flying when the sweep
#: is interrupted; each batch holds one member (two per duration group, two workers).
SWEEP = f"""base = "{SCENARIOS / 'case2_vtol.toml'}"
runs = 4
[vary]
sim.duration = [0.2, 300.0]
disturbance.wind.scale = {{ uniform = [0.5, 1.0] }}
"""


def children(pid: int) -> set[int]:
    """The processes whose parent is ``pid`` (from /proc)."""
    out = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.add(int(stat.parent.name))
    return out


def alive(pid: int) -> bool:
    """``pid`` exists and is not a zombie."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def read_rows(out: Path) -> list[dict[str, str]]:
    import csv

    with open(out / "runs.csv", newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.parametrize("executor", ["batch", "local"])
def test_ctrl_c_in_a_sweep_keeps_the_finished_rows_and_stops_every_worker(tmp_path, executor):
    """Ctrl-C arrives right after the second row came back (as the progress callback runs):
    the sweep stops within a second, writes the two finished rows, and no worker is left."""
    import multiprocessing

    from quad_vtol.studies.sweep import load_sweep, run_sweep

    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP)
    seen = []
    stopped_at: list[float] = []
    before = set(multiprocessing.active_children())   # other tests' processes, still exiting

    def progress(row: dict) -> None:
        seen.append(row["index"])
        if len(seen) == 2:
            stopped_at.append(time.monotonic())
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(load_sweep(path), tmp_path / "out", executor=executor, workers=2,
                  progress=progress, plots=False)
    assert time.monotonic() - stopped_at[0] < 2.0
    assert not [p for p in multiprocessing.active_children()
                if p.is_alive() and p not in before]          # none of this sweep's workers
    rows = read_rows(tmp_path / "out")
    assert [row["index"] for row in rows] == ["0", "1"]
    assert all(row["status"] == "completed" for row in rows)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["finished"] == 2


def _wait_until_it_ignores_sigterm(pid: int, timeout_s: float = 60.0) -> None:
    """Wait until process ``pid`` ignores SIGTERM (Linux: the SigIgn mask of
    /proc/PID/status; elsewhere a fixed 2 s)."""
    status = Path(f"/proc/{pid}/status")
    if not status.exists():
        time.sleep(2.0)
        return
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        ignored = next(int(line.split()[1], 16) for line in status.read_text().splitlines()
                       if line.startswith("SigIgn:"))
        if ignored >> (signal.SIGTERM - 1) & 1:
            return
        time.sleep(0.02)
    raise AssertionError(f"process {pid} did not come to ignore SIGTERM")


def test_a_second_interrupt_while_a_pool_is_stopped_waits_until_every_worker_is_gone():
    """Ctrl-C pressed twice (or ``timeout``, which signals the process and then its group):
    the second lands while stop_pool waits out its grace period for a worker that does not
    end on SIGTERM (a user controller that swallows the KeyboardInterrupt). It used to stop
    stop_pool there, the worker was never killed, and the interpreter hung at exit joining
    the pool (found by an adversarial review). Now it is acted on once the worker is gone."""
    import concurrent.futures as cf
    import functools
    import multiprocessing
    import threading

    from quad_vtol.studies.sweep.executors import stop_pool

    pool = cf.ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"),
                                  initializer=functools.partial(
                                      signal.signal, signal.SIGTERM, signal.SIG_IGN))
    pool.submit(time.sleep, 60)
    deadline = time.monotonic() + 30
    while not pool._processes and time.monotonic() < deadline:
        time.sleep(0.01)
    (worker,) = pool._processes.values()
    _wait_until_it_ignores_sigterm(worker.pid)        # its initializer has run
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT))
    try:
        timer.start()
        with pytest.raises(KeyboardInterrupt):
            stop_pool(pool, grace_s=1.0)              # the SIGINT comes 0.3 s into the wait
        assert not worker.is_alive() and worker.exitcode == -signal.SIGKILL
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
        if worker.is_alive():
            worker.kill()


def _stubborn(items: list) -> list:
    """A unit of work that outlives SIGTERM (a user controller swallowing the interrupt)."""
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    time.sleep(120)
    return []


def test_a_second_interrupt_while_members_flown_alone_are_stopped_stops_every_pool(
        monkeypatch):
    """Members flown alone, a pool each: a second Ctrl-C while the first pool is stopped is
    held until every pool is (each stop_pool held it only for its own pool, so the loop over
    the pools was cut after the first, the others' workers left alive: found by a review)."""
    import threading

    from quad_vtol.studies.sweep import executors

    pools = []
    spawn = executors._spawn_pool
    monkeypatch.setattr(executors, "_spawn_pool", lambda n: pools.append(spawn(n)) or pools[-1])
    workers: list = []

    def interrupt_twice():
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and len(workers) < 2:
            workers[:] = [w for p in pools for w in (p._processes or {}).values()]
            time.sleep(0.02)
        for w in workers:
            _wait_until_it_ignores_sigterm(w.pid)
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.3)                                # within the first pool's grace
        os.kill(os.getpid(), signal.SIGINT)

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    thread = threading.Thread(target=interrupt_twice, daemon=True)
    try:
        thread.start()
        with pytest.raises(KeyboardInterrupt):
            executors._fly_alone([0, 1], _stubborn, (), 2, lambda row: None)
        thread.join(10)
        assert len(workers) == 2 and not any(w.is_alive() for w in workers)
    finally:
        signal.signal(signal.SIGINT, previous)
        for w in workers:
            if w.is_alive():
                w.kill()


def test_a_stopped_pool_keeps_no_row_for_a_member_it_did_not_finish(monkeypatch):
    """Ctrl-C while a pool's workers fly: the rows that come back while it is being stopped
    are kept if their members finished, but a member stopped in flight, or queued and
    returned unflown by a worker told to stop, comes back "interrupted" and gets no row (it
    used to be kept, with 0 physics steps, and counted as finished). The pool is a stand-in
    whose every unit of work has come back by the time the first row is reported."""
    import concurrent.futures as cf

    from quad_vtol.studies.sweep.executors import execute_pool

    class ComeBackAtOnce:
        def __init__(self, **_kwargs):
            self._processes: dict = {}

        def submit(self, fn, *args):
            future = cf.Future()
            future.set_result(fn(*args))
            return future

        def shutdown(self, wait=True, cancel_futures=False):
            pass

    def unit(tasks):
        return [{"index": i, "status": "completed" if i % 2 else "interrupted"} for i in tasks]

    seen = []

    def done(row):
        seen.append(row)
        if len(seen) == 1:
            raise KeyboardInterrupt                    # Ctrl-C as the first row arrives

    monkeypatch.setattr(cf, "ProcessPoolExecutor", ComeBackAtOnce)
    with pytest.raises(KeyboardInterrupt):
        execute_pool([[1], [2], [3], [4], [5]], unit, (), 2, done)
    after = seen[1:]                                   # reported while stopping
    assert all(row["status"] == "completed" for row in after), after
    assert {1, 3, 5} <= {row["index"] for row in seen}


@pytest.mark.parametrize(("signum", "group"), [(signal.SIGTERM, False), (signal.SIGINT, True)])
def test_a_signal_stops_a_batch_sweep_at_once_with_no_orphan_workers(tmp_path, signum, group):
    """SIGTERM to the command (``kill``) or SIGINT to its process group (Ctrl-C in a
    terminal): exit 130 within about a second, runs.csv and summary.json written, every
    worker process gone."""
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP)
    out = tmp_path / "out"
    proc = launch("sweep", str(path), "--out", str(out), "--workers", "2", "--no-plots",
                  session=True)
    try:
        _signal_a_sweep(proc, out, signum, group)
    finally:  # whatever failed, leave nothing running
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


@pytest.mark.parametrize(("executor", "how"), [("local", "script"), ("batch", "script"),
                                             ("dask", "script"), ("dask", "module")])
def test_through_the_console_script_a_stopped_sweeps_workers_print_nothing(tmp_path, executor,
                                                                           how):
    """The installed script (a file: spawn runs it again in every pool worker), or ``python
    -m quad_vtol.cli``: Ctrl-C to the group ends the sweep with one line. The workers used to
    take the script's start-up handlers and each print "quad-vtol: interrupted" when the
    pool stopped them, and a LocalCluster's Dask workers their KeyboardInterrupt tracebacks
    (found by a user test)."""
    if executor == "dask":
        pytest.importorskip("dask.distributed")
    script = Path(sys.executable).with_name("quad-vtol")
    if how == "script" and not script.is_file():
        pytest.skip("no installed quad-vtol script beside this interpreter")
    command = [str(script)] if how == "script" else [sys.executable, "-m", "quad_vtol.cli"]
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP if executor != "dask" else      # members of ~2 s: a worker's
                    f'base = "{SCENARIOS / "case2_vtol.toml"}"\nruns = 8\n'   # loop answers
                    '[set]\n"sim.duration" = 30.0\n[vary]\n'                 # the signal
                    '"vehicle.mass" = { uniform = [1.4, 1.6] }\n')
    proc = subprocess.Popen([*command, "sweep", str(path), "--out", str(tmp_path / "out"),
                             "--workers", "2", "--no-plots", "--executor", executor],
                            cwd=tmp_path, text=True, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True)
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and len(children(proc.pid)) < 2:
            time.sleep(0.1)
        while time.monotonic() < deadline and not list((tmp_path / "out").glob(
                "runs.*.partial.jsonl")):             # a first row: the workers fly
            time.sleep(0.1)
        time.sleep(1.0)                               # the workers fly their long members
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert proc.returncode == 130, err
    assert err.count("interrupted") == 1 and "Traceback" not in err, err


def test_a_spawned_worker_of_the_console_script_ignores_ctrl_c_from_its_first_import():
    """A pool or Dask worker runs the script again as __mp_main__ while it starts; a Ctrl-C
    to the group then must not end its imports with a traceback (the parent stops it), nor
    take the command's start-up handler: SIGINT ignored, SIGTERM at its default; and
    mujoco's import starts no glfw version-check process (its traceback when the pool
    stopped the worker)."""
    code = ("import multiprocessing, signal\n"
            "multiprocessing.current_process().name = 'SpawnProcess-1'\n"
            "import quad_vtol.console, mujoco, sys\n"
            "print(signal.getsignal(signal.SIGINT) is signal.SIG_IGN,\n"
            "      signal.getsignal(signal.SIGTERM) is signal.SIG_DFL,\n"
            "      'glfw' not in sys.modules)\n")          # no version-check subprocess
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT, timeout=60, env=env)
    assert proc.stdout.split() == ["True", "True", "True"], proc.stderr


def _signal_a_sweep(proc: subprocess.Popen, out: Path, signum: int, group: bool) -> None:
    deadline = time.monotonic() + 20
    workers: set[int] = set()
    while time.monotonic() < deadline and len(workers) < 2:
        time.sleep(0.1)
        workers = children(proc.pid)
    time.sleep(4.0)  # the short members finish, the long ones fly
    workers |= children(proc.pid)
    assert workers
    if group:
        os.killpg(proc.pid, signum)
    else:
        proc.send_signal(signum)
    t0 = time.monotonic()
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert time.monotonic() - t0 < 3.0
    assert "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True
    assert summary["finished"] == len(read_rows(out)) < 4
    deadline = time.monotonic() + 3
    while time.monotonic() < deadline and any(alive(pid) for pid in workers):
        time.sleep(0.1)
    assert not [pid for pid in workers if alive(pid)]


def test_ctrl_c_in_reproduce_stops_the_study_and_writes_the_finished_ones(tmp_path):
    out = tmp_path / "rep"
    proc = launch("reproduce", "--only", "eq31", "--only", "case1", "--out", str(out))
    try:
        time.sleep(4.0)  # eq31 (analytic, about a second) is done, case1 flies
        proc.send_signal(signal.SIGINT)
        t0 = time.monotonic()
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == 130, err
    assert time.monotonic() - t0 < 3.0
    assert "Traceback" not in err
    results = json.loads((out / "reproduction.json").read_text())
    assert results["interrupted"] in ("eq31", "case1")
    assert "case1" not in results
    assert "Interrupted" in (out / "reproduction.md").read_text()


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_every_command_exits_130_on_a_signal_in_start_up(tmp_path, signum):
    log = tmp_path / "good.mcap"
    assert main(["run", str(SCENARIOS / "case2_vtol.toml"), "--duration", "0.2",
                 "--out", str(log)]) == 0
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(SWEEP)
    case2 = str(SCENARIOS / "case2_vtol.toml")
    commands = {
        "run": ["run", case2, "--out", str(tmp_path / "r.mcap")],
        "compare": ["compare", case2, "--out", str(tmp_path / "cmp")],
        "reproduce": ["reproduce", "--only", "case2", "--out", str(tmp_path / "rep")],
        "plot": ["plot", str(log), "--out", str(tmp_path / "figs")],
        "render": ["render", str(log), "--out", str(tmp_path / "v.mp4")],
        "sweep": ["sweep", str(sweep), "--out", str(tmp_path / "sw")],
        "inspect": ["inspect", str(log)],
        "recover": ["recover", str(log), "--out", str(tmp_path / "fixed.mcap")],
    }
    procs = {}
    for name, argv in commands.items():  # each signalled 50 ms into its own start-up
        procs[name] = launch(*argv)
        time.sleep(0.05)
        procs[name].send_signal(signum)
    for name, proc in procs.items():
        _, err = proc.communicate(timeout=30)
        assert (proc.returncode, "Traceback" in err) == (130, False), (name, err)


def test_a_signal_swallowed_where_it_landed_still_ends_the_command_as_interrupted(
        monkeypatch, capsys):
    """A signal handled inside a weakref callback (as in an import's module lock, which a
    fresh-clone CI run hit 50 ms into `inspect`) raises KeyboardInterrupt where Python only
    prints "Exception ignored" and goes on: the command must still exit 130, quietly."""
    import argparse
    import importlib
    import os
    import weakref

    cli = importlib.import_module("quad_vtol.cli.main")

    class Thing:
        pass

    def command(args: argparse.Namespace) -> int:
        thing = Thing()
        ref = weakref.ref(thing, lambda _: os.kill(os.getpid(), signal.SIGINT))
        del thing                               # the callback runs, the signal lands in it
        assert ref() is None
        return 0

    def parser() -> argparse.ArgumentParser:
        p = argparse.ArgumentParser()
        p.set_defaults(func=command, debug=False)
        return p

    monkeypatch.setattr(cli, "build_parser", parser)
    assert cli.main([]) == 130
    err = capsys.readouterr().err
    assert "Traceback" not in err and "interrupted" in err


def test_a_worker_told_to_stop_flies_no_further_member(tmp_path, monkeypatch):
    """SIGTERM ends a worker's logged member (log finished); the member the pool had already
    queued for that worker then returns at once, unflown, with no log: it used to start, and
    its unfinished log was left when the worker was killed after its grace period."""
    from quad_vtol.sim import logged_run
    from quad_vtol.sim.flight import Flight
    from quad_vtol.studies.sweep.members import run_task
    from quad_vtol.studies.sweep.spec import Task

    monkeypatch.setattr(logged_run, "_terminated", False)
    base = SCENARIOS / "case2_vtol.toml"
    runner = Flight.mujoco(load_scenario(base, ["sim.duration=1"]))
    result = logged_run.run_with_log(runner, tmp_path / "first.mcap",
                                     progress=lambda t: os.kill(os.getpid(), signal.SIGTERM))
    assert result.status == "interrupted" and logged_run.terminated()
    logs = tmp_path / "logs"
    row = run_task(base, Task(index=2, seed=1, overrides=("sim.duration=1",), values={}), logs)
    assert row["status"] == "interrupted" and row["physics_steps"] == 0
    assert row["reason"] == "Ctrl-C or SIGTERM"
    assert not logs.exists()


def test_signals_deferred_holds_a_signal_that_another_thread_receives():
    """A SIGTERM while outputs are written waits for the block's end, even when the kernel
    hands it to another thread (it picks any thread not blocking it: a pool's, a progress
    bar's); it is then acted on once, by the handler from before the block."""
    import threading

    from quad_vtol.signals import signals_deferred

    seen = []
    previous = signal.signal(signal.SIGTERM, lambda signum, frame: seen.append(signum))
    try:
        with signals_deferred():
            sender = threading.Thread(target=os.kill, args=(os.getpid(), signal.SIGTERM))
            sender.start()
            sender.join()
            time.sleep(0.05)                   # the handler would have run by now
            assert seen == []
        assert seen == [signal.SIGTERM]
    finally:
        signal.signal(signal.SIGTERM, previous)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_while_the_log_is_begun_still_finishes_it(tmp_path, monkeypatch, signum):
    """The window between creating the MCAP file and the try that finishes it: a signal
    that lands while the writer is made (here: from inside its constructor) is acted on once
    the log can be finished, so the file is a whole log saying 'interrupted', never a
    partial one."""
    from quad_vtol.log import read_log
    from quad_vtol.scenario.params import load_scenario
    from quad_vtol.sim import logged_run
    from quad_vtol.sim.flight import Flight

    class SignalledWriter(logged_run.RunLogWriter):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            os.kill(os.getpid(), signum)        # the file exists, the writer is not yet kept
            time.sleep(0.05)                    # the handler would have run by now

    monkeypatch.setattr(logged_run, "RunLogWriter", SignalledWriter)
    monkeypatch.setattr(logged_run, "_terminated", False)
    runner = Flight.mujoco(load_scenario(SCENARIOS / "case2_vtol.toml", ["sim.duration=1"]))
    out = tmp_path / "begun.mcap"
    with pytest.raises(KeyboardInterrupt):
        logged_run.run_with_log(runner, out)
    assert read_log(out).summary["status"] == "interrupted"


@pytest.mark.parametrize("finish", ["commit", "keep_interrupted"])
def test_a_signal_while_a_video_is_being_finished_keeps_every_frame(tmp_path, finish):
    """Ctrl-C as the encoder flushes its last frames (commit after a whole render, or
    keep_interrupted after a first Ctrl-C) used to discard the video; the finish now holds
    the signal, which acts once the file has its name: all five frames are there."""
    import av
    import numpy as np

    from quad_vtol.viz.render.video import VideoWriter

    out = tmp_path / "v.mp4"
    writer = VideoWriter(out, 64, 48, 10)
    for i in range(5):
        writer.write(np.full((48, 64, 3), 40 * i, dtype=np.uint8))
    join = writer._thread.join

    def join_with_a_signal(*args):
        signal.raise_signal(signal.SIGINT)           # lands while the encoder finishes
        join(*args)

    writer._thread.join = join_with_a_signal
    with pytest.raises(KeyboardInterrupt):
        getattr(writer, finish)()
    kept = out if finish == "commit" else tmp_path / "v.interrupted.mp4"
    with av.open(str(kept)) as video:
        assert sum(1 for _ in video.decode(video=0)) == 5
    assert not list(tmp_path.glob("*.partial"))


LOGGED_SWEEP = f"""base = "{SCENARIOS / 'case2_vtol.toml'}"
[vary]
sim.duration = [0.2, 0.2, 0.2, 0.2, 0.2, 300.0, 300.0]
"""


@pytest.mark.parametrize("executor", ["local", "dask"])
def test_an_interrupted_sweeps_logs_are_those_of_its_rows(tmp_path, executor, monkeypatch):
    """Ctrl-C as the first row comes back, with --logs: every member whose log finished as
    completed has its row (the dask executor dropped the rows of members finished but not
    yet taken: 13 logs, 11 rows, found by a user test), and logs/ keeps no log finished as
    interrupted and no partial file of a member without a row (the members in flight left
    them beside rows that do not exist)."""
    if executor == "dask":
        pytest.importorskip("dask.distributed")
    from quad_vtol.log import read_log
    from quad_vtol.studies.sweep import load_sweep, run_sweep, runner

    path = tmp_path / "sweep.toml"
    path.write_text(LOGGED_SWEEP)
    out = tmp_path / "out"
    completed_logs: list[int] = []
    drop = runner.drop_rowless_logs

    def note_then_drop(log_dir, finished, before):
        for log in sorted(log_dir.glob("run_*.mcap")):
            if read_log(log).summary["status"] == "completed":
                completed_logs.append(int(log.stem.split("_")[1]))
        drop(log_dir, finished, before)

    monkeypatch.setattr(runner, "drop_rowless_logs", note_then_drop)
    calls = []

    def progress(row: dict) -> None:   # Ctrl-C as the first row comes back, once
        calls.append(row)
        if len(calls) == 1:
            time.sleep(1.0)            # the other short members finish meanwhile
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(load_sweep(path), out, executor=executor, workers=2, logs=True,
                  progress=progress, plots=False)
    rows = {int(row["index"]) for row in read_rows(out)}
    assert rows and set(completed_logs) <= rows
    for log in (out / "logs").glob("run_*.mcap"):
        assert int(log.stem.split("_")[1]) in rows or (
            read_log(log).summary["status"] == "completed")
    assert not list((out / "logs").glob("*.partial"))


def test_an_interrupted_rerun_keeps_the_logs_a_killed_run_left(tmp_path):
    """A sweep killed outright leaves its finished logs (and no summary.json); its rerun with
    --force, interrupted at its first row, removes none of them (it removed every log
    without a row of its own: found by a review)."""
    from quad_vtol.studies.sweep import load_sweep, run_sweep

    path = tmp_path / "sweep.toml"
    path.write_text(f'base = "{SCENARIOS / "case2_vtol.toml"}"\n[vary]\n'
                    'sim.duration = [0.1, 0.1, 0.1, 0.1]\n')
    out = tmp_path / "out"
    run_sweep(load_sweep(path), out, executor="local", workers=1, logs=True, plots=False)
    (out / "summary.json").unlink()                        # as if killed before its tables
    (out / "runs.csv").unlink()
    before = {p.name: p.read_bytes() for p in (out / "logs").iterdir()}
    assert len(before) == 4

    def stop_at_once(row: dict) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(load_sweep(path), out, executor="local", workers=1, logs=True, force=True,
                  progress=stop_at_once, plots=False)
    after = {p.name for p in (out / "logs").iterdir()}
    assert set(before) <= after


#: In a fresh interpreter (no resource tracker yet, as in the command): a pool worker is
#: sent SIGINT every millisecond from its spawn until its first task has come back.
_CTRL_C_AT_A_STARTING_WORKER = """
import os, signal, time
from quad_vtol.studies.sweep.executors import _spawn_pool, _spawning
pool = _spawn_pool(1)
with _spawning():
    future = pool.submit(os.getpid)
(worker,) = pool._processes.values()
sent = 0
while not future.done():
    os.kill(worker.pid, signal.SIGINT)
    sent += 1
    time.sleep(0.001)
print(future.result() == worker.pid, sent > 10,
      signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, []))
pool.shutdown()
"""


@pytest.mark.skipif(not hasattr(signal, "pthread_sigmask"), reason="no signal masks")
def test_a_pool_worker_survives_ctrl_c_from_its_first_instruction():
    """Ctrl-C reaches the whole process group; a worker still in its start-up (Python's
    ``site``, the imports, before its initializer ignores SIGINT) used to die with a
    traceback of its half-done import (seen once in a sweep stopped 1.5 s after it began).
    Now it starts with SIGINT blocked, by a mask the spawn keeps, so a Ctrl-C sent at it
    every millisecond from its spawn on neither ends it nor prints anything; and the
    command's own thread has SIGINT unblocked again once the worker is spawned. Without the
    mask the worker dies and the pool breaks (checked)."""
    proc = subprocess.run([sys.executable, "-c", _CTRL_C_AT_A_STARTING_WORKER],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.stdout.split() == ["True", "True", "False"], proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr and "KeyboardInterrupt" not in proc.stderr


def test_a_ctrl_c_while_a_worker_is_spawned_is_acted_on_after_it():
    """The mask that keeps a starting worker deaf holds a Ctrl-C to this process too: it is
    acted on when the block ends (with the handler from before), not lost."""
    from quad_vtol.signals import sigint_blocked, signals_deferred

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt), signals_deferred(), sigint_blocked():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)               # the handler would have run by now
            reached_the_end = True
        assert reached_the_end
        assert signal.SIGINT not in signal.pthread_sigmask(signal.SIG_BLOCK, [])
    finally:
        signal.signal(signal.SIGINT, previous)


#: In a fresh interpreter: a dask sweep of two short members, while a thread sends SIGINT
#: every millisecond to every child process of this one (the LocalCluster's workers and the
#: resource tracker) from before the cluster starts until the sweep has ended.
_CTRL_C_AT_STARTING_DASK_WORKERS = """
import os, signal, sys, threading, time
from pathlib import Path
from quad_vtol.cli.main import main

def children():
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == os.getpid():
            out.append(int(stat.parent.name))
    return out

done = threading.Event()
hit = set()

def pester():
    while not done.is_set():
        for pid in children():
            try:
                os.kill(pid, signal.SIGINT)
                hit.add(pid)
            except OSError:
                pass
        time.sleep(0.001)

thread = threading.Thread(target=pester, daemon=True)
thread.start()
code = main(["sweep", sys.argv[1], "--out", sys.argv[2], "--executor", "dask",
             "--workers", "2", "--no-plots"])
done.set()
print(code, len(hit) >= 2)
"""


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
def test_dask_workers_survive_ctrl_c_from_their_first_instruction(tmp_path):
    """As for a pool's workers: the LocalCluster's worker processes start with SIGINT
    blocked (the cluster is started within the block, and its event loop's thread, which
    spawns them, keeps the mask), so a Ctrl-C at them from their first instruction neither
    ends them nor prints a traceback, and the sweep finishes every member. Without the mask
    they died in Python's ``site`` with a traceback of the half-done import (checked)."""
    pytest.importorskip("dask.distributed")
    sweep = tmp_path / "s.toml"
    sweep.write_text(f'base = "{SCENARIOS / "case2_vtol.toml"}"\n[set]\nsim.duration = 0.2\n'
                     '[vary]\n"vehicle.mass" = [1.4, 1.6]\n')
    proc = subprocess.run([sys.executable, "-c", _CTRL_C_AT_STARTING_DASK_WORKERS,
                           str(sweep), str(tmp_path / "out")],
                          capture_output=True, text=True, cwd=ROOT, timeout=180)
    assert proc.stdout.splitlines()[-1:] == ["0 True"], proc.stderr[-3000:]  # after its table
    assert "Traceback" not in proc.stderr and "KeyboardInterrupt" not in proc.stderr, \
        proc.stderr[-3000:]
    assert [row["status"] for row in read_rows(tmp_path / "out")] == ["completed"] * 2
