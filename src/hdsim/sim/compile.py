"""Compiling the loop once, before the workers start, in two processes at once.

numba compiles ``sim.loop.advance`` and every kernel under it on the first run after an
edit or an install (37 s on this machine, one core) and caches them; a dask worker then loads
them (0.2–1 s) instead of compiling the same kernels beside the others. Cold, the loop's
two halves compile at the same time: ``control`` (every controller kernel and structural
rule, about half of it) in a child process, ``sense`` and ``actuate`` (encoder, faults,
plant) here; then ``advance`` here, which loads both from the cache (docs/PERFORMANCE.md).
"""

from __future__ import annotations

import multiprocessing
import signal

import numba
import numpy as np

from hdsim.config import Config
from hdsim.params import overlay
from hdsim.sim.loop import actuate, advance, control, sense
from hdsim.sim.simulator import build, log_arrays, loop_arguments, simulate


def compile_loop(config: Config, controller: str) -> None:
    """Have numba's cache hold the loop for ``controller``'s types (its run of one sample);
    nothing to do, and nothing loaded here, where it holds it already."""
    one = overlay(config, {"sim": {"duration": config.sim.ctrl_dt}})
    parts = build(one, controller)
    args = loop_arguments(parts, log_arrays(parts, 1), 0, 1)
    if _cached(advance, args):
        return
    child = multiprocessing.get_context("spawn").Process(
        target=_compile_control, args=(one, controller), name="hdsim compile", daemon=True)
    child.start()
    try:
        _compile_plant_side(args)
        child.join()
    finally:
        if child.is_alive():              # Ctrl-C here: the child's compile is not waited for
            child.terminate()
            child.join()
    if child.exitcode != 0:
        raise RuntimeError(f"compiling the controllers' kernels in a child process failed "
                           f"(exit code {child.exitcode}; its traceback is above)")
    simulate(one, controller)


def _cached(dispatcher, args: tuple) -> bool:
    """Whether ``dispatcher`` is compiled for ``args`` in memory or in numba's cache: the
    first thing its compile looks at (numba's private ``_cache``; if it moves, no)."""
    try:
        sig = tuple(numba.typeof(a) for a in args)
        return sig in dispatcher.overloads or dispatcher._cache.load_overload(
            sig, dispatcher.targetctx) is not None
    except AttributeError:
        return False


def _compile_control(config: Config, controller: str) -> None:
    """``control`` for the parts' types, by one call (in the child process, which leaves
    Ctrl-C to the parent: it terminates the child)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parts = build(config, controller)
    control(tuple(c.arrays for c in parts.ctrls), parts.meas, parts.plant.params.counts_per_rad,
            np.zeros(2))


def _compile_plant_side(args: tuple) -> None:
    """``sense`` and ``actuate`` for the types of ``advance``'s arguments, by one call of each."""
    (mj_step, _, _, k, _, dt, cpr, max_gap, plant, encoder, faults, ref_coef, ref_table,
     ref_state, ctrls, log, meas, rng) = args
    sense(k, dt, plant, encoder, faults, ref_coef, ref_table, ref_state, meas)
    actuate(mj_step, k, cpr, max_gap, plant, faults, ctrls, log, meas, np.zeros(2), rng)
