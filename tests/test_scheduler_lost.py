"""A Dask scheduler lost in the middle of a batch (issue 33, "Also"): one line saying it went
away, how many runs finished (kept) and how many did not, exit code 2; no traceback."""

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from dask_cluster import DASK, free_port

import hdsim
from hdsim import REPO_ROOT


@pytest.mark.skipif(not DASK.exists(), reason="dask command-line tools not installed")
def test_a_scheduler_lost_mid_run_is_one_line_and_exit_2(tmp_path):
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "cwd": tmp_path}
    scheduler = subprocess.Popen([str(DASK), "scheduler", "--host", "127.0.0.1", "--port",
                                  str(port), "--no-dashboard"], **quiet)
    time.sleep(2)
    worker = subprocess.Popen([str(DASK), "worker", address, "--nworkers", "1", "--nthreads", "1",
                               "--no-dashboard"], **quiet)
    err = tmp_path / "err.txt"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(hdsim.__file__).parents[1]),
                                                         str(REPO_ROOT)])}
    try:
        from distributed import Client

        with Client(address, timeout=60) as client:    # the worker in before the compare starts:
            client.wait_for_workers(1, timeout=120)    # else it says "no workers yet" first
        with err.open("w") as f:
            compare = subprocess.Popen(
                [sys.executable, "-m", "experiments.compare", "--duration", "2", "--seeds", "4",
                 "--methods", "pi,pid", "--rerun", "off", "--scheduler", address,
                 "--out", str(tmp_path / "out")], cwd=REPO_ROOT, env=env, stdout=subprocess.DEVNULL,
                stderr=f)
            deadline = time.monotonic() + 400
            while " 1/8 " not in err.read_text() and time.monotonic() < deadline:
                time.sleep(0.2)
            scheduler.kill()
            code = compare.wait(timeout=120)
    finally:
        for p in (worker, scheduler):
            p.terminate()
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
    lines = [ln for ln in err.read_text().replace("\r", "\n").splitlines()
             if ln.strip() and not ln.startswith("compare")]           # the progress bar
    assert code == 2 and len(lines) == 1, err.read_text()
    assert lines[0].startswith(f"error: the Dask scheduler {address} went away"), lines[0]
    assert "runs finished (kept in the cache)" in lines[0] and "did not" in lines[0], lines[0]
