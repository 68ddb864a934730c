"""``hdsim.jit.kernel``: numba-compiled without Python wrappers, callable from Python through
its twin, compiled once per argument type."""

import os
import subprocess
import sys
from typing import NamedTuple

import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic
from numba.np.arrayobj import make_array

from hdsim.jit import borrowed, kernel


@kernel(cache=False)
def _scale(x, s):
    return x * s


@njit
def _both_signs(x):
    return _scale(x, 1) + _scale(x, -1) + _scale(x, 2)


def _wrapped(dispatcher) -> list[bool]:
    """Per compiled signature: whether its code holds a CPython wrapper."""
    return [any("cpython" in f.name for f in cres.library._final_module.functions)
            for cres in dispatcher.overloads.values()]


def test_a_kernel_has_no_python_wrapper_and_its_twin_serves_python():
    assert _both_signs(2.0) == 4.0
    assert _scale(2.0, 3) == 6.0                      # from Python: the twin
    assert _wrapped(_scale) == [False]                # one signature for the constants 1, -1, 2
    assert _wrapped(_scale.from_python) == [True]
    assert _scale.from_python.py_func.__qualname__ == "_scale_from_python"   # its own cache files


def test_keyword_arguments_from_python():
    assert _scale(2.0, s=4) == 8.0


MODULE = """
from numba import njit
from hdsim.jit import kernel

@kernel
def scale(x, s):
    return x * s

@njit(cache=True)
def twice(x):
    return scale(x, 2)
"""

RUN = """
import sys
from numba import types
sys.path.insert(0, sys.argv[1])
from mod import scale, twice
from hdsim.sim.compile import _cached
print(_cached(twice, (types.float64,)), end=" ")
scale.compile((types.float64, types.int64))
print(twice(1.0), scale(2.0, 3), len(scale.stats.cache_hits),
      len(scale.from_python.stats.cache_hits))
"""


def test_kernel_and_twin_cache_apart_and_a_missing_data_file_is_not_cached(tmp_path):
    """In numba's cache, a kernel and its twin have files of their own that a second process
    loads; ``compile._cached`` says "cached" only where the index's data file is there."""
    (tmp_path / "mod.py").write_text(MODULE)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}

    def run():
        proc = subprocess.run([sys.executable, "-c", RUN, str(tmp_path)], capture_output=True,
                              text=True, env=env, timeout=300)
        assert proc.returncode == 0, proc.stderr
        return proc.stdout.split()

    assert run() == ["False", "2.0", "6.0", "0", "0"]
    assert run() == ["True", "2.0", "6.0", "1", "1"]
    files = sorted(p.name for p in (tmp_path / "numba").rglob("*.nbi"))
    assert any("scale_from_python" in f for f in files) and any(".scale-" in f for f in files)
    for data in (tmp_path / "numba").rglob("mod.twice-*.nbc"):
        data.unlink()
    assert run()[0] == "False"


def test_the_loop_runs_on_one_named_bundle_and_ends_with_a_status():
    """advance takes the run's state as one LoopInputs (built by loop_inputs) and the samples
    to run; it says how it ended with a Status, whose stops are worded by Status.why."""
    from hdsim.config import Config
    from hdsim.params import overlay
    from hdsim.sim.loop import LoopInputs, Status, advance
    from hdsim.sim.simulator import build, log_arrays, loop_inputs

    parts = build(overlay(Config(), {"sim": {"duration": 0.01}}), "pi")
    loop = loop_inputs(parts, log_arrays(parts, 10))
    assert isinstance(loop, LoopInputs) and loop.ctrls[0] is parts.ctrls[0].arrays
    k, status, detail = advance(loop, 0, 10)
    assert (k, status, detail) == (10, Status.ENDED, 0) and type(status) is Status
    assert Status.NON_FINITE.why(0, 0.0, 1.0) == "non-finite state, input or controller output"


@intrinsic
def _counted(typingctx, array):
    """Whether numba counts references on ``array`` (it has a meminfo)."""
    def codegen(context, builder, signature, args):
        meminfo = make_array(signature.args[0])(context, builder, value=args[0]).meminfo
        return builder.icmp_unsigned("!=", meminfo, cgutils.get_null_value(meminfo.type))

    return types.boolean(array), codegen


class _Bundle(NamedTuple):
    values: np.ndarray
    nested: tuple
    rng: np.random.Generator
    n: int


@njit
def _through_borrowed(bundle):
    inner = borrowed(bundle)
    inner.values[0] += 1.0                              # the caller's memory
    counted = (_counted(bundle.values), _counted(inner.values), _counted(inner.nested[0]),
               _counted(inner.nested[1]))
    return counted, inner.rng.standard_normal(), inner.n, inner.nested[1][0]


def test_borrowed_arrays_are_the_callers_without_reference_counts():
    """``jit.borrowed``: every array of a nested tuple loses its meminfo, the data is the
    caller's, and the other members (a Generator, an int) pass through; a thousand calls
    leave the caller's objects' reference counts as they were."""
    values, ints = np.zeros(3), np.array([4], np.int64)
    bundle = _Bundle(values, (np.ones(2), ints), np.random.default_rng(1), 7)
    expected = np.random.default_rng(1).standard_normal(1001)
    counted, draw, n, first = _through_borrowed(bundle)
    assert counted == (True, False, False, False)
    assert (values[0], draw, n, first) == (1.0, expected[0], 7, 4)
    before = [sys.getrefcount(x) for x in (values, ints, bundle.rng)]
    for _ in range(999):
        _through_borrowed(bundle)
    assert [sys.getrefcount(x) for x in (values, ints, bundle.rng)] == before
    assert values[0] == 1000.0
    assert bundle.rng.standard_normal() == expected[1000]   # the Generator's state moved on
