"""A worker process of the local Dask cluster that ends (issue 33: SIGTERM to a worker; a run
that crashes the interpreter or runs out of memory): the command says in one line what
happened and how many runs it kept, exit code 2, no traceback (was a 30-line traceback of
``Nanny failed to start`` or ``KilledWorker``, exit 1). Each in a child process."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import hdsim
from hdsim import REPO_ROOT

ENDS_ITS_PROCESS = """
import os
import numpy as np

class Killer:
    def __init__(self, config):
        pass

    def reset(self, rng):
        pass

    def step(self, t, x_counts, v, reference):
        if t > 0.05:
            os._exit(137)            # as the kernel's OOM killer ends a process
        return np.zeros(2)
"""


def _compare(tmp_path, methods, **env):
    err = tmp_path / "err.txt"
    path = os.pathsep.join([str(Path(hdsim.__file__).parents[1]), str(REPO_ROOT)])
    with err.open("w") as f:
        proc = subprocess.Popen([sys.executable, "-m", "experiments.compare", "--methods", methods,
                                 "--workers", "2", "--duration", "0.2", "--rerun", "off",
                                 "--out", str(tmp_path / "o")], cwd=REPO_ROOT, stdout=subprocess.DEVNULL,
                                stderr=f, env={**os.environ, "PYTHONPATH": path, **env})
    return proc, err


def _said(err: Path) -> list[str]:
    """stderr's lines but the progress bar's."""
    return [ln for ln in err.read_text().replace("\r", "\n").splitlines()
            if ln.strip() and not ln.startswith("compare")]


def _workers(pid: int) -> list[int]:
    """The pids of ``pid``'s worker processes (multiprocessing's spawned children)."""
    ps = subprocess.run(["ps", "-ww", "-o", "pid=,args=", "--ppid", str(pid)], capture_output=True,
                        text=True).stdout
    return [int(ln.split()[0]) for ln in ps.splitlines() if "spawn_main" in ln]


def test_a_worker_stopped_as_the_cluster_starts_is_one_line_and_exit_2(tmp_path):
    proc, err = _compare(tmp_path, "pi,pid")
    try:
        deadline = time.monotonic() + 300
        while not _workers(proc.pid):
            assert proc.poll() is None and time.monotonic() < deadline, err.read_text()
            time.sleep(0.05)
        os.kill(_workers(proc.pid)[0], signal.SIGTERM)
        code = proc.wait(timeout=300)
    finally:
        proc.kill()
    lines = _said(err)
    assert code == 2 and len(lines) == 1, err.read_text()
    assert lines[0].startswith("error: the local Dask cluster did not start"), lines[0]
    assert "0 of 2 runs finished (kept in the cache), 2 did not" in lines[0], lines[0]


def test_a_run_that_ends_its_worker_process_is_one_line_and_exit_2(tmp_path):
    (tmp_path / "killer.py").write_text(ENDS_ITS_PROCESS)
    proc, err = _compare(tmp_path, f"{tmp_path / 'killer.py'}:Killer,pi",
                         DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES="0")   # at the first death
    try:
        code = proc.wait(timeout=300)
    finally:
        proc.kill()
    lines = _said(err)
    assert code == 2 and len(lines) == 1, err.read_text()
    assert "killer.py:Killer member 0 seed 0 ended every worker process that ran it" in lines[0]
    assert " of 2 runs finished (kept in the cache)" in lines[0], lines[0]
