"""The compiled control loop: samples k0… of a run in one call, MuJoCo stepped from inside.

Per 1 ms sample (6.2.4) three kernels, which are the only definition of a sample:
``sense`` (encoder, faults on the reading, reference model of each motor), ``control``
(each motor's controller), ``actuate`` (logging, faults on the plant and the command, ZOH
input chain and physics substeps, the divergence checks). ``advance`` runs them for every
sample; a controller written in Python is called between ``sense`` and ``control`` through
``callback`` (a ctypes function, ``controllers.python_api``); the Gymnasium environment
calls them from Python (``sense``, then ``external_sample`` per step). ``advance`` returns
when the run ends, when it diverges, when a Python controller fails, or when a network's
event buffer needs emptying by the caller.
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import NamedTuple

import mujoco
import numba
import numpy as np
from numba import njit

from hdsim.controllers.base import U_A, U_K, U_SL, M
from hdsim.controllers.kernel import controller_step
from hdsim.controllers.reference import reference_sample
from hdsim.jit import borrowed, kernel
from hdsim.loop_layout import (
    A_M,
    CALLBACK,
    COUNT,
    E_COUNTS,
    HELD,
    M_SWITCH,
    N_NODES,
    Q_M_RAD,
    RESISTANCE,
    U_A_V,
    U_K_V,
    U_SL_V,
    U_V,
    V_EST,
    V_M,
    V_TRUE,
    VEL,
    X_COUNTS,
    X_M,
    X_M_COUNTS,
    Q,
    T,
)
from hdsim.network.network import EVENT_BUFFER
from hdsim.plant.encoder import encoder_read
from hdsim.plant.faults import faults_actuate, faults_change_plant, faults_sense
from hdsim.plant.plant import (
    ROTOR_DOF,
    ROTOR_QPOS,
    busy,
    loop_gap,
    plant_step,
    resistances,
    schedule,
)
from hdsim.structural.rules import FUZZY

NO_CALLBACK = CALLBACK(lambda k: 0)                         # for runs of compiled controllers


class Status(IntEnum):
    """How a call of ``advance`` or ``external_sample`` ended; ``why`` words a stop."""

    RUNNING = 0            # the sample passed the divergence checks
    ENDED = 1              # every sample asked for is done
    DRAIN = 2              # a network's event buffer is to be emptied: call again
    NON_FINITE = 3         # the run diverged: a state, input or controller output not finite
    LOOP_GAP = 4           # the run diverged: the five-bar's loop opened beyond tolerance
    MUJOCO_WARNING = 5     # the run diverged: MuJoCo warned (detail: which warning)
    CONTROLLER_ERROR = 6   # the Python controller failed (its reason: PythonLoop.error)

    def why(self, detail: int, gap: float, max_gap: float) -> str:
        """A divergence's one-line reason, from the loop's detail and the loop gap (m) of
        the sample that stopped it against its tolerance (m)."""
        if self is Status.NON_FINITE:
            return "non-finite state, input or controller output"
        if self is Status.LOOP_GAP:
            return f"loop gap {gap * 1e3:.4g} mm exceeds {max_gap * 1e3:.4g} mm"
        return f"MuJoCo warning {mujoco.mjtWarning(detail).name}"


class LogArrays(NamedTuple):
    """What a run records, preallocated for its whole length."""

    series: np.ndarray         # (len(SERIES), steps, 2)
    gap: np.ndarray            # (steps,) loop gap, m
    every: np.ndarray          # int64: samples per snapshot, per arm frame
    snap_c0: np.ndarray        # (snapshots, 2) Ĉ_0, V
    snap_weights: np.ndarray   # (snapshots, 2, n) Ĉ_i, V
    snap_active: np.ndarray    # (snapshots, 2, n) α_i
    arm_ids: np.ndarray        # int64: the bodies of the arm's polyline
    arm_xyz: np.ndarray        # (frames, bodies, 3) m
    counts: np.ndarray         # int64: snapshots taken, arm frames taken



class MotorLog(NamedTuple):
    """The arrays of one motor's ControllerArrays that ``actuate`` records and checks, built
    once per run (``simulator.loop_inputs``): a kernel takes every array of a tuple it is
    handed as arguments, and the controller's holds 39."""

    state: np.ndarray          # ControllerArrays.state: u_k, u_a, u_sl, m, …
    c0: np.ndarray             # its network's Ĉ_0 (1,), V
    weights: np.ndarray        # Ĉ_i (n,), V
    active: np.ndarray         # α_i > 0 (n,)
    rule_kind: int             # its structural rule's kind (FUZZY: FA2 judges every node)


@kernel
def sense(k, dt, plant, encoder, faults, ref_coef, ref_table, ref_state, meas) -> None:
    """What the controllers see at sample k, into ``meas`` (``loop_layout``'s offsets): the
    encoder reading with its faults and each motor's reference (x_m, ẋ_m, ẍ_m)."""
    t = k * dt
    count = np.empty(2, np.int64)
    vel, q = np.empty(2), np.empty(2)
    for j in range(2):
        q[j] = plant.qpos[plant.ids[ROTOR_QPOS + j]]
    encoder_read(encoder, q, t, count, vel)
    faults_sense(faults, t, count, vel)
    meas[T] = t
    for j in range(2):
        x_m, v_m, a_m = reference_sample(ref_coef[j], ref_table[j], ref_state[j], t)
        meas[COUNT + j], meas[VEL + j], meas[Q + j] = count[j], vel[j], q[j]
        meas[X_M + j], meas[V_M + j], meas[A_M + j] = x_m, v_m, a_m


@kernel(inline=True)
def control(ctrls, meas, counts_per_rad, plant, u) -> None:
    """Each motor's DAC volts into u; a motor whose last computation overran the period
    (``plant.busy``) misses this sample and keeps its pending command (6.2.3)."""
    pitch = 1.0 / counts_per_rad
    u[0] = _control_motor(ctrls[0], 0, meas, pitch, plant)   # ctrls[j] for a j not known
    u[1] = _control_motor(ctrls[1], 1, meas, pitch, plant)   # when compiled copies all arrays


@kernel(inline=True)
def _control_motor(c, j, meas, pitch, plant) -> float:
    if busy(plant, j):
        return plant.pending_u[j]
    return controller_step(c, meas[T], meas[COUNT + j] * pitch, meas[VEL + j], meas[X_M + j],
                           meas[V_M + j], meas[A_M + j])


@kernel
def actuate(mj_step, k, counts_per_rad, max_gap, plant, faults, motors, log, meas, u, rng):
    """Log sample k, apply u to the plant for one period; returns (status, detail) of the
    divergence checks. ``motors``: each motor's MotorLog."""
    t = meas[T]
    r = resistances(plant)
    _log_motor(log, k, 0, motors[0], counts_per_rad, plant, meas, u, r[0])
    _log_motor(log, k, 1, motors[1], counts_per_rad, plant, meas, u, r[1])
    if log.snap_weights.shape[2] and k % log.every[0] == 0:
        n = log.counts[0]
        _snapshot(log, n, 0, motors[0])
        _snapshot(log, n, 1, motors[1])
        log.counts[0] = n + 1
    faults_change_plant(faults, t, plant)
    u_plant = u.copy()
    faults_actuate(faults, t, u_plant)
    _schedule_motor(plant, 0, u_plant[0], int(log.series[N_NODES, k, 0]), motors[0].rule_kind)
    _schedule_motor(plant, 1, u_plant[1], int(log.series[N_NODES, k, 1]), motors[1].rule_kind)
    plant_step(mj_step, plant, rng)
    log.gap[k] = loop_gap(plant)
    if k % log.every[1] == 0:
        n = log.counts[1]
        for b in range(log.arm_ids.shape[0]):
            for i in range(3):
                log.arm_xyz[n, b, i] = plant.xpos[log.arm_ids[b], i]
        log.counts[1] = n + 1
    return _divergence(plant, log.gap[k], max_gap, u, motors)


@kernel(inline=True)
def _log_motor(log, k, j, motor, counts_per_rad, plant, meas, u, resistance) -> None:
    """Motor j's part of sample k's row of ``log.series`` (motor: its MotorLog)."""
    s, x_m = log.series, meas[X_M + j]
    s[E_COUNTS, k, j] = meas[COUNT + j] - x_m * counts_per_rad
    s[X_M_COUNTS, k, j] = x_m * counts_per_rad
    s[U_K_V, k, j], s[U_A_V, k, j] = motor.state[U_K], motor.state[U_A]
    s[U_SL_V, k, j], s[M_SWITCH, k, j] = motor.state[U_SL], motor.state[M]
    s[N_NODES, k, j] = _count_nonzero(motor.active)
    s[HELD, k, j] = 1.0 if busy(plant, j) else 0.0
    s[U_V, k, j] = u[j]
    s[X_COUNTS, k, j] = meas[COUNT + j]
    s[Q_M_RAD, k, j] = meas[Q + j]
    s[V_EST, k, j] = meas[VEL + j]
    s[V_TRUE, k, j] = plant.qvel[plant.ids[ROTOR_DOF + j]]
    s[RESISTANCE, k, j] = resistance


@kernel(inline=True)
def _snapshot(log, n, j, motor) -> None:
    """Motor j's network (its MotorLog) into snapshot n, element by element: numba's slice
    assignment is slow to compile (PERFORMANCE.md)."""
    log.snap_c0[n, j] = motor.c0[0]
    weights, active = motor.weights, motor.active
    for i in range(log.snap_weights.shape[2]):
        log.snap_weights[n, j, i] = weights[i]
        log.snap_active[n, j, i] = active[i]


@kernel(inline=True)
def _schedule_motor(plant, j, u, nodes, rule_kind) -> None:
    """Motor j's command, computed this sample unless it is still busy, due after its
    compute time: FA2 judges every node (6.2.3's fuzzy part)."""
    if not busy(plant, j):
        if rule_kind == FUZZY:
            schedule(plant, j, u, nodes, 0)
        else:
            schedule(plant, j, u, 0, nodes)


class LoopInputs(NamedTuple):
    """Everything the compiled loop reads and writes but the samples to run: one run's
    state, built by ``sim.simulator.loop_inputs``."""

    mj_step: object              # MuJoCo's mj_step as the loop calls it (plant.mujoco_c.MJ_STEP)
    callback: object             # the Python controller's (CALLBACK), or NO_CALLBACK
    python: bool                 # call ``callback`` each sample
    dt: float                    # s, the control period (sim.ctrl_dt)
    counts_per_rad: float        # encoder counts per motor rad
    max_gap: float               # m: a loop gap beyond it stops the run
    plant: tuple                 # PlantArrays
    encoder: tuple               # EncoderArrays
    faults: tuple                # FaultArrays
    ref_coef: tuple              # per motor: the reference model's coefficients,
    ref_table: tuple             # its tip-path table
    ref_state: tuple             # and its state
    ctrls: tuple                 # per motor: ControllerArrays
    motors: tuple                # per motor: MotorLog, views of ctrls for actuate
    log: LogArrays               # what the run records
    meas: np.ndarray             # (MEAS_SIZE,) what sense writes (loop_layout's offsets)
    rng: np.random.Generator     # the run's one Generator


@njit(cache=True, no_cfunc_wrapper=True)
def external_sample(loop, k, u):
    """Sample k with the volts already in the controllers' slots (``python_api.PythonMotor``),
    then sense sample k + 1: the Gymnasium environment's step, in one call."""
    control(loop.ctrls, loop.meas, loop.counts_per_rad, loop.plant, u)
    status, detail = actuate(loop.mj_step, k, loop.counts_per_rad, loop.max_gap, loop.plant,
                             loop.faults, loop.motors, loop.log, loop.meas, u, loop.rng)
    sense(k + 1, loop.dt, loop.plant, loop.encoder, loop.faults, loop.ref_coef, loop.ref_table,
          loop.ref_state, loop.meas)
    return status, detail


@njit(cache=True, no_cfunc_wrapper=True)
def advance(loop, k, steps):
    """Run samples k, k+1, … < steps of the run ``loop`` (LoopInputs), calling its
    ``callback`` each sample if ``loop.python``. Returns (next k, status, detail): status
    ENDED, DRAIN (empty the event buffers, then call again), CONTROLLER_ERROR (the Python
    controller failed at sample next k; detail: its code), or why the run diverged at sample
    next k − 1 (detail: MuJoCo's warning)."""
    u = np.empty(2)
    # every field read once, before the samples, its arrays borrowed (``jit.borrowed``): a
    # field read from the bundle inside the loop, or a tuple handed to a kernel, costs numba
    # a reference count on each of its arrays, an atomic add and subtract (docs/PERFORMANCE.md)
    (mj_step, callback, python, dt, counts_per_rad, max_gap, plant, encoder, faults, ref_coef,
     ref_table, ref_state, ctrls, motors, log, meas, rng) = borrowed(loop)
    events_1, events_2 = ctrls[0].net.n_events, ctrls[1].net.n_events
    while k < steps:
        if events_1[0] > EVENT_BUFFER or events_2[0] > EVENT_BUFFER:
            return k, Status.DRAIN, 0
        sense(k, dt, plant, encoder, faults, ref_coef, ref_table, ref_state, meas)
        if python:
            code = callback(k)
            if code != 0:
                return k, Status.CONTROLLER_ERROR, code
        control(ctrls, meas, counts_per_rad, plant, u)
        status, detail = actuate(mj_step, k, counts_per_rad, max_gap, plant, faults, motors, log,
                                 meas, u, rng)
        k += 1
        if status != Status.RUNNING:
            return k, status, detail
    return k, Status.ENDED, 0


def compiled_advance(loop: LoopInputs):
    """``advance`` compiled for the types of ``loop`` (loaded from numba's cache, or compiled),
    as a function taking the same arguments. Calling it skips numba's dispatch, which on every
    call types each array of the bundle in Python (its ctypes function and Generator defeat
    the dispatcher's C fast path), milliseconds a call (docs/PERFORMANCE.md)."""
    return advance.compile((numba.typeof(loop), numba.int64, numba.int64))


@kernel
def _count_nonzero(x) -> int:
    """np.count_nonzero(x) for a 1-D x, at a fifth of its compile."""
    n = 0
    for i in range(x.shape[0]):
        if x[i] != 0:
            n += 1
    return n


@kernel(inline=True)
def _divergence(plant, gap, max_gap, u, motors):
    total = u[0] + u[1]                       # NaN and inf spread through sums
    for i in range(plant.qpos.shape[0]):
        total += plant.qpos[i]
    for i in range(plant.qvel.shape[0]):
        total += plant.qvel[i]
    for state in (motors[0].state, motors[1].state):
        total += state[U_K] + state[U_A] + state[U_SL]
    if not math.isfinite(total):
        return Status.NON_FINITE, 0
    if gap > max_gap:
        return Status.LOOP_GAP, 0
    for i in range(plant.warnings.shape[0]):
        if plant.warnings[i] > 0:
            return Status.MUJOCO_WARNING, i
    return Status.RUNNING, 0
