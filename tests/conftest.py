import os
import signal
from datetime import timedelta

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

import hdsim
from hdsim.config import load_config

hdsim.use_kernel_cache()     # as every entry point: kernels cached per source version, checked

# Every run of the suite draws the same examples (CI must not depend on luck), each within
# a deadline that catches a hang long before CI's; `HYPOTHESIS_PROFILE=explore` draws anew.
settings.register_profile("ci", derandomize=True, deadline=timedelta(seconds=20),
                          suppress_health_check=[HealthCheck.too_slow], print_blob=True)
settings.register_profile("explore", deadline=timedelta(seconds=20),
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


def _distributing(config) -> bool:
    """Whether this is pytest-xdist's controller of workers (``-n 2``, as .ci/run runs the
    suite), not one of its workers nor a suite in one process."""
    return getattr(config.option, "dist", "no") != "no" and not hasattr(config, "workerinput")


def pytest_sessionstart(session):
    """Under pytest-xdist, the loop's kernels compiled here, once, before the workers start
    (xdist starts them after this hook): otherwise both workers' first runs compile the same
    kernels at once, on an empty cache (CI's) twice the work. The suite's runs share one
    specialization of the loop; a cached one is only looked up (``sim.compile.compile_loop``)."""
    if _distributing(session.config) and not session.config.option.collectonly:
        from hdsim.sim.compile import compile_loop

        compile_loop(load_config(), "pi")


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


def config(**sections):
    """The default configuration with some sections overridden."""
    return load_config(**sections)


def default_sigint() -> None:
    """preexec_fn of a child the test sends SIGINT: a shell's background job (``cmd &``
    without job control, as CI may start the suite) ignores SIGINT, the child would inherit
    that and Python would install no KeyboardInterrupt handler."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.fixture(scope="session")
def default_compare(tmp_path_factory):
    """The 5 s default compare as a user types it (a child process, the recording saved),
    run once for the tests that read what it leaves: tests/test_pinned.py its table,
    tests/test_smoke.py its files, figures and recording; once for the whole suite under
    pytest-xdist too (its workers share the parent of their temporary folders: the first to
    ask runs it, under a lock, and leaves the process's result beside it for the other).
    Returns (the finished process, its --out folder)."""
    import fcntl
    import json
    import subprocess
    import sys

    from hdsim import REPO_ROOT

    shared = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        shared = shared.parent                      # every worker's basetemp is beside the others'
    out, done = shared / "default_compare" / "cmp", shared / "default_compare" / "process.json"
    out.parent.mkdir(exist_ok=True)
    with open(shared / "default_compare.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)            # the other worker waits for the first one's
        if not done.exists():
            proc = subprocess.run([sys.executable, "-m", "experiments.compare", "--duration", "5",
                                   "--rerun", "save", "--out", str(out)],
                                  capture_output=True, text=True, cwd=REPO_ROOT, timeout=900)
            done.write_text(json.dumps([proc.args, proc.returncode, proc.stdout, proc.stderr]))
    return subprocess.CompletedProcess(*json.loads(done.read_text())), out


@pytest.fixture
def bounded():
    """The test fails after 120 s rather than wait for ever (on a FIFO's writer, say)."""
    def timed_out(signum, frame):
        raise TimeoutError("blocked for 120 s")

    previous = signal.signal(signal.SIGALRM, timed_out)
    signal.alarm(120)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)
