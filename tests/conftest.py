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
    tests/test_smoke.py its files, figures and recording. Returns (the finished process, its
    --out folder)."""
    import subprocess
    import sys

    from hdsim import REPO_ROOT

    out = tmp_path_factory.mktemp("default_compare") / "cmp"
    proc = subprocess.run([sys.executable, "-m", "experiments.compare", "--duration", "5",
                           "--rerun", "save", "--out", str(out)],
                          capture_output=True, text=True, cwd=REPO_ROOT, timeout=900)
    return proc, out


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
