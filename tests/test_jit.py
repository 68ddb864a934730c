"""``hdsim.jit.kernel``: numba-compiled without Python wrappers, callable from Python through
its twin, compiled once per argument type."""

from numba import njit

from hdsim.jit import kernel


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
