"""Compiling the loop once, before the workers start, in two processes at once.

numba compiles ``sim.loop.advance`` and every kernel under it on the first run after an
edit or an install and caches them; a dask worker then loads them instead of compiling
the same kernels beside the others (what each costs: docs/PERFORMANCE.md). Cold, the
loop's parts compile at the same time: the adaptive controller's kernel (the networks and
structural rules under it, about half of the work) in a child process; ``sense``,
``actuate`` (encoder, faults, plant) and the other controllers' kernels here; then
``advance`` here, which loads them all from the cache and compiles on one core, the other
one free for the workers to start (docs/PERFORMANCE.md).
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from collections.abc import Callable

import numba
import numpy as np

from hdsim.catalog import make_controller
from hdsim.config import Config
from hdsim.controllers.base import KERNELS
from hdsim.controllers.python_api import PythonMotor, is_python_controller
from hdsim.kernel_cache import use_kernel_cache
from hdsim.params import overlay
from hdsim.sim.loop import LoopInputs, actuate, advance, sense
from hdsim.sim.simulator import build, log_arrays, loop_inputs, simulate

ADAPTIVE_KERNEL = "adaptive"     # the kernel with most of the controllers' code under it
FLOATS = (numba.float64,) * 6     # t, x, v, x_m, v_m, a_m of controller_step


def compile_loop(config: Config, controller: str, idle: Callable[[], None] = lambda: None) -> None:
    """Have numba's cache hold the loop for ``controller``'s types (its run of one sample);
    nothing to do, and nothing loaded here, where it holds it already. ``idle()`` is called
    as soon as the compile leaves a core to other work: at once when the loop is cached,
    else when ``advance`` is left to compile, on one core."""
    one = overlay(config, {"sim": {"duration": config.sim.ctrl_dt}})
    if is_python_controller(controller):
        ctrl = PythonMotor()                  # the slot a Python controller's volts go through
    else:
        ctrl = make_controller(controller, one, 1)
        ctrl.reset(np.random.default_rng(0))
    ctrl_type = numba.typeof(ctrl.arrays)
    # the child first: building the parts compiles what they call from Python
    child = None if _cached(*KERNELS.signature(ADAPTIVE_KERNEL, ctrl_type, *FLOATS)) else \
        multiprocessing.get_context("spawn").Process(
            target=_compile_controllers, args=(ctrl_type,), name="hdsim compile",
            daemon=True)                  # its types: the arrays would block start()
    try:
        if child is not None:
            child.start()
        parts = build(one, controller)
        loop = loop_inputs(parts, log_arrays(parts, 1))
        compiled = _cached(advance, tuple(numba.typeof(a) for a in (loop, 0, 1)))
        if not compiled:
            _compile_plant_side(loop)
            if child is not None:
                child.join()
    finally:   # Ctrl-C, or the loop cached whole (its kernel's entry lost): not waited for
        if child is not None and child.is_alive():
            child.terminate()
            child.join()
    if not compiled and child is not None and child.exitcode != 0:
        raise RuntimeError(f"compiling the controllers' kernels in a child process failed "
                           f"(exit code {child.exitcode}; its traceback is above)")
    idle()
    if not compiled:
        simulate(one, controller)


def _cached(dispatcher, sig: tuple) -> bool:
    """Whether ``dispatcher`` is compiled for the numba types ``sig`` in memory or in
    numba's cache: its index names a data file that is there (without loading it: numba's
    private ``_cache``; if that moves, or the index is damaged, no)."""
    try:
        if sig in dispatcher.overloads:
            return True
        cache = dispatcher._cache
        data = cache._cache_file._load_index().get(
            cache._index_key(sig, dispatcher.targetctx.codegen()))
        return data is not None and os.path.isfile(cache._cache_file._data_path(data))
    except Exception:      # numba's private API moved, or a damaged index: load_overload says so
        return False


def _compile_controllers(ctrl_type) -> None:
    """The adaptive controller's kernel, the networks and structural rules under it, for
    ``ctrl_type``, the numba type of a motor's controller arrays (in the child process, which
    leaves Ctrl-C to the parent: it terminates the child)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    use_kernel_cache()                   # the parent's folder (NUMBA_CACHE_DIR), checked files
    KERNELS.compile(ctrl_type, *FLOATS, names=[ADAPTIVE_KERNEL])


def _compile_plant_side(loop: LoopInputs) -> None:
    """``sense``, ``actuate`` and every controller kernel but the adaptive one, for the types
    of the run ``loop``."""
    _compile(sense, 0, loop.dt, loop.plant, loop.encoder, loop.faults, loop.ref_coef,
             loop.ref_table, loop.ref_state, loop.meas)
    _compile(actuate, loop.mj_step, 0, loop.counts_per_rad, loop.max_gap, loop.plant, loop.faults,
             loop.motors, loop.log, loop.meas, np.zeros(2), loop.rng)
    others = [n for n in KERNELS.names() if n != ADAPTIVE_KERNEL]
    KERNELS.compile(numba.typeof(loop.ctrls[0]), *FLOATS, names=others)


def _compile(kernel, *args) -> None:
    """``kernel`` compiled for the types of ``args`` as compiled code calls it (a call from
    Python would compile its twin, ``hdsim.jit``)."""
    kernel.compile(tuple(numba.typeof(a) for a in args))
