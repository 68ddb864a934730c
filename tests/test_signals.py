"""SIGINT and SIGTERM (issue 26): every command stops within signals.STOP_S of the first one,
whatever it is blocked in, keeping what it finished; a scheduler that does not speak Dask's
protocol is refused within the connect timeout. Each case in a subprocess, sockets on
127.0.0.1 only, every wait bounded."""

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest
from conftest import default_sigint

from hdsim import REPO_ROOT
from hdsim.signals import GRACE_S, STOP_S
from hdsim.sim.batch import SCHEDULER_TIMEOUT_S

STUCK = """
import pathlib, time
import numpy as np

class Stuck:
    '''Fine for 0.05 s, then never returns from step: {how}.'''
    def __init__(self, config):
        pass

    def reset(self, rng):
        pass

    def step(self, t, x_counts, v, reference):
        if t < 0.05:
            return np.zeros(2)
        pathlib.Path({marker!r}).touch()
        {loop}
"""
LOOPS = {
    "busy": "while True:\n            pass",
    "asleep": "while True:\n            time.sleep(0.1)",
    "deaf": "while True:\n            try:\n                time.sleep(0.1)\n"
            "            except BaseException:\n                pass",    # swallows KeyboardInterrupt
}


def _start(args, **kwargs):
    return subprocess.Popen([sys.executable, *args], cwd=REPO_ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint, **kwargs)


def _wait_for(condition, proc, timeout=120.0):
    deadline = time.monotonic() + timeout
    while not condition():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.02)


def _stop(proc, sig):
    """Send ``sig``; (seconds until the process ended, stdout, stderr)."""
    t0 = time.monotonic()
    proc.send_signal(sig)
    try:
        stdout, stderr = proc.communicate(timeout=30)
    finally:
        proc.kill()
    return time.monotonic() - t0, stdout, stderr


@pytest.mark.parametrize("how, sig", [("busy", signal.SIGINT), ("asleep", signal.SIGTERM),
                                      ("deaf", signal.SIGTERM)])
def test_a_run_whose_controller_is_stuck_in_step_stops_at_once(tmp_path, how, sig):
    marker = tmp_path / "stuck"
    path = tmp_path / "stuck.py"
    path.write_text(STUCK.format(how=how, marker=str(marker), loop=LOOPS[how]))
    out = tmp_path / "o"
    proc = _start(["-m", "hdsim", "run", "--controller", f"{path}:Stuck", "--duration", "5",
                   "--rerun", "off", "--out", str(out)])
    _wait_for(marker.exists, proc)
    elapsed, stdout, stderr = _stop(proc, sig)
    assert elapsed < STOP_S and proc.returncode == 130, (elapsed, stderr)
    assert "Traceback" not in stderr
    if how == "deaf":          # the signal's KeyboardInterrupt was swallowed: the watchdog ends it
        assert elapsed >= GRACE_S and "stopped at once" in stderr
        assert not (out / "summary.json").exists()
    else:                      # the run stops at the sample under way and keeps the ones before
        assert "interrupted at t = 0.050 s: wrote what was simulated" in stdout
        summary = json.loads((out / "summary.json").read_text())
        assert summary["interrupted"] is True and not summary["diverged"]
        assert summary["duration_s"] == pytest.approx(0.050)


def _start_stuck(tmp_path, command: str, more: str = "", methods_after: str = ""):
    """``command`` ("hdsim run" or "experiments.compare") of an asleep Stuck controller (with
    ``more`` code in its file; the compare's other ``methods_after`` it), into tmp_path/o,
    once it is stuck."""
    marker = tmp_path / "stuck"
    path = tmp_path / "stuck.py"
    path.write_text(STUCK.format(how="asleep", marker=str(marker), loop=LOOPS["asleep"]) + more)
    common = ["--duration", "5", "--rerun", "off", "--out", str(tmp_path / "o")]
    if command == "hdsim run":
        proc = _start(["-m", "hdsim", "run", "--controller", f"{path}:Stuck", *common])
    else:
        proc = _start(["-m", "experiments.compare", "--methods", f"{path}:Stuck{methods_after}",
                       "--workers", "1", *common])
    _wait_for(marker.exists, proc)
    return proc


SLOW_TEARDOWN = '''

class SlowTeardown:
    """Its end takes 5 s, as Python's teardown of every module can on a loaded machine."""
    def __del__(self):
        time.sleep(5)

kept_until_the_end = SlowTeardown()
'''


@pytest.mark.parametrize("command", ["hdsim run", "experiments.compare"])
def test_a_stopped_command_does_not_wait_for_pythons_teardown(tmp_path, command):
    """After a signal the process ends once atexit's handlers ran: the interpreter's teardown
    of its modules (2.4-3.7 s of garbage collection after a compare on a loaded machine,
    during which the watchdog thread cannot run) is skipped, through both entry points
    (``hdsim``'s and ``experiments/*.py``'s). Fails (5 s) where it is waited for."""
    out = tmp_path / "o"
    proc = _start_stuck(tmp_path, command, SLOW_TEARDOWN)
    elapsed, stdout, stderr = _stop(proc, signal.SIGTERM)
    assert elapsed < STOP_S and proc.returncode == 130, (elapsed, stderr)
    assert "interrupted" in stdout + stderr and "Traceback" not in stderr
    if command == "hdsim run":
        assert json.loads((out / "summary.json").read_text())["interrupted"] is True


def test_a_compare_whose_cluster_never_starts_stops_at_once(tmp_path):
    """The first SIGTERM is not lost while the cluster's start (a scheduler that never
    answers) is waited for, nor at the process's exit."""
    code = ("import sys, time\nimport hdsim.sim.batch as batch\n"
            "batch._start_cluster = lambda scheduler, workers: time.sleep(3600)\n"
            "batch.compile_kernels = lambda jobs, idle=None: idle()\n"
            "from experiments.compare import main\n"
            "if __name__ == '__main__':\n    sys.exit(main())\n")
    script = tmp_path / "hang.py"
    script.write_text(code)
    proc = _start([str(script), "--methods", "pi,fuzzy-wavelet", "--duration", "0.1",
                   "--workers", "2", "--rerun", "off", "--out", str(tmp_path / "o")],
                  env={**os.environ, "PYTHONPATH": f"{REPO_ROOT / 'src'}:{REPO_ROOT}"})
    line = proc.stderr.readline()
    assert "2 to run" in line, line + proc.communicate()[1]
    time.sleep(0.5)
    elapsed, _, stderr = _stop(proc, signal.SIGTERM)
    assert elapsed < STOP_S and proc.returncode == 130, (elapsed, stderr)
    assert "skipped 2 runs" in stderr and "interrupted" in stderr


def _serve(handler) -> tuple[str, threading.Event]:
    """A listening socket on 127.0.0.1 whose connections ``handler(conn)`` gets, in a thread."""
    server = socket.create_server(("127.0.0.1", 0))
    done = threading.Event()

    def loop():
        server.settimeout(0.1)
        kept = []
        while not done.is_set():
            try:
                conn, _ = server.accept()
            except TimeoutError:
                continue
            kept.append(conn)
            handler(conn)
        for c in kept:
            c.close()
        server.close()

    threading.Thread(target=loop, daemon=True).start()
    return f"tcp://127.0.0.1:{server.getsockname()[1]}", done


def _http(conn) -> None:
    conn.settimeout(1.0)
    try:
        conn.recv(65536)
        conn.sendall(b"HTTP/1.0 400 Bad Request\r\nContent-Length: 0\r\n\r\n")
    except OSError:
        pass


def _refused(module, args, address):
    """``python -m module args --scheduler address``: (seconds, exit code, stderr's lines)."""
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", module, *args, "--scheduler", address],
                          cwd=REPO_ROOT, capture_output=True, text=True, timeout=SCHEDULER_TIMEOUT_S + 60)
    return time.monotonic() - t0, proc.returncode, [ln for ln in proc.stderr.splitlines() if ln.strip()]


@pytest.mark.parametrize("handler", [lambda conn: None, _http], ids=["silent", "http"])
@pytest.mark.parametrize("module", ["experiments.compare", "experiments.calibrate",
                                    "experiments.sensitivity"])
def test_a_scheduler_that_does_not_speak_dask_is_refused_in_time(tmp_path, handler, module):
    """Refused in one line within the connect timeout (and the start-up), nothing written."""
    if module != "experiments.compare":            # the study extra's, checked before --scheduler
        pytest.importorskip("optuna" if module == "experiments.calibrate" else "SALib")
    address, done = _serve(handler)
    try:
        elapsed, code, err = _refused(module, ["--out", str(tmp_path / "o")], address)
    finally:
        done.set()
    assert code == 2 and len(err) == 1 and address in err[0] and "not a Dask scheduler" in err[0], err
    assert elapsed < SCHEDULER_TIMEOUT_S + 15
    assert not (tmp_path / "o").exists()


def test_a_real_scheduler_passes_the_check(capsys):
    from distributed import LocalCluster

    from hdsim.cli import check_scheduler

    with LocalCluster(n_workers=0, processes=False, protocol="tcp://", host="127.0.0.1",
                      scheduler_kwargs={"dashboard": False}) as cluster:
        check_scheduler(cluster.scheduler_address)
    assert "no workers yet" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["hdsim run", "experiments.compare"])
def test_a_second_ctrl_c_during_the_shutdown_of_the_first_ends_in_one_line(tmp_path, command):
    """Ctrl-C pressed again (and again) while the first one's shutdown runs: the process still
    ends within STOP_S, exit code 130, with one line saying it was interrupted and no
    traceback (a second KeyboardInterrupt raised in the shutdown's own code printed one)."""
    proc = _start_stuck(tmp_path, command, methods_after=",pi")
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    while proc.poll() is None and time.monotonic() - t0 < 10:
        time.sleep(0.005)
        proc.send_signal(signal.SIGINT)              # every 5 ms until it has ended
    elapsed = time.monotonic() - t0
    stdout, stderr = proc.communicate(timeout=30)
    said = [ln for ln in (stdout + stderr).splitlines() if ln.startswith("interrupted")]
    assert proc.returncode == 130 and elapsed < STOP_S, (elapsed, stderr)
    assert "Traceback" not in stderr and len(said) == 1, stdout + stderr


def test_a_second_signal_to_a_run_that_swallowed_the_first_says_so_and_stops_at_once(tmp_path):
    """A controller that swallows the first Ctrl-C: a second one ends the process at once,
    and the one line says it was the second signal (it said "still busy 1.5 s after the
    signal" 0.3 s after it)."""
    marker = tmp_path / "stuck"
    path = tmp_path / "stuck.py"
    path.write_text(STUCK.format(how="deaf", marker=str(marker), loop=LOOPS["deaf"]))
    proc = _start(["-m", "hdsim", "run", "--controller", f"{path}:Stuck", "--duration", "5",
                   "--rerun", "off", "--out", str(tmp_path / "o")])
    _wait_for(marker.exists, proc)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    time.sleep(0.3)
    elapsed, stdout, stderr = _stop(proc, signal.SIGINT)
    said = [ln for ln in (stdout + stderr).splitlines() if ln.startswith("interrupted")]
    assert proc.returncode == 130 and time.monotonic() - t0 < GRACE_S, (elapsed, stderr)
    assert said == ["interrupted: a second signal, stopped at once (the files written so far are "
                    "whole; the work under way is lost)"], stdout + stderr


LEAVES_A_THREAD = """
import threading, time
import numpy as np

class T:
    '''Starts a thread that outlives the run (not a daemon): Python's exit waits for it.'''
    def __init__(self, config):
        threading.Thread(target=time.sleep, args=(3600,), name="the controller's").start()

    def reset(self, rng):
        pass

    def step(self, t, x_counts, v, reference):
        return np.zeros(2)
"""


def test_a_controller_that_leaves_a_thread_running_does_not_keep_the_process(tmp_path):
    """The run was written, then the process waited for the thread for ever (and a signal
    there was a traceback from threading's shutdown)."""
    path = tmp_path / "threaded.py"
    path.write_text(LEAVES_A_THREAD)
    out = tmp_path / "o"
    proc = _start(["-m", "hdsim", "run", "--controller", f"{path}:T", "--duration", "0.1",
                   "--rerun", "off", "--out", str(out)])
    try:
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        proc.kill()
    assert proc.returncode == 0, stderr
    assert (out / "summary.json").is_file() and f"wrote {out}" in stdout
    assert "note: 1 thread(s) still running 2 s after the command ended (the controller's" in stderr
