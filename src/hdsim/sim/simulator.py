"""The 1 kHz control loop over the plant: one controller per motor, ZOH, physics substeps.

``simulate`` builds the parts, runs the compiled loop (``sim.loop.advance``) and returns a
``Run`` holding the time series of the run's files (README.md, "One run"), the node events
and periodic network snapshots. The controller is a built-in one (compiled) or a Python one
(``controllers.python_api``, called back from the same loop); the reference the thesis's
triangle or a tip path through the inverse kinematics. A non-finite state, a loop gap past
tolerance, a MuJoCo warning or a failing Python controller stops the run at once; the run
keeps what it had and says why.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hdsim.catalog import make_controller
from hdsim.config import Config
from hdsim.controllers.base import Controller
from hdsim.controllers.python_api import PythonLoop, PythonMotor, is_python_controller
from hdsim.controllers.reference import ReferenceModel
from hdsim.controllers.tip_path import motor_tables
from hdsim.kinematics import FiveBarGeometry
from hdsim.loop_layout import MEAS_SIZE, SERIES, SNAPSHOT_PERIOD_S
from hdsim.params import to_dict
from hdsim.plant import Encoder, Plant
from hdsim.plant.faults import Faults
from hdsim.plant.mujoco_c import MJ_STEP, profiler_off
from hdsim.sim.loop import NO_CALLBACK, LogArrays, LoopInputs, MotorLog, Status, compiled_advance

ESTIMATE_PERIOD_S = 1.0
ARM_PERIOD_S = 0.05
CHUNK_S = 0.5      # simulated seconds per call of the compiled loop: Ctrl-C is seen between calls
CHUNK_SUBSTEPS = 2000   # at most this many physics substeps per call (a few ms), whatever sim_dt
ARM_BODIES = ("link_1", "distal_1", "end_effector", "distal_2", "link_2")  # the arm's polyline


@dataclass
class Run:
    """One run of a controller on both motors (``simulate``): the per-sample series of
    loop_layout.SERIES, the networks' events and snapshots, the arm's frames, and how it
    ended. Arrays are in the units their names say; ``steps`` = samples run, which is fewer
    than ``duration / ctrl_dt`` if the run stopped early (``status``, ``diverged``) or was
    interrupted."""

    controller: str
    seed: int
    config: Config
    t_s: np.ndarray                              # (steps,)
    series: dict[str, np.ndarray]                # name → (steps, 2)
    loop_gap_m: np.ndarray                       # (steps,)
    events: list[list[tuple]]                    # per motor: network events
    snapshots: list[dict] = field(default_factory=list)  # t_s, active (2, n), weights, c0
    arm_t_s: np.ndarray | None = None            # times of arm_xyz_m
    arm_xyz_m: np.ndarray | None = None          # (frames, 5, 3): base, elbow, tip, elbow, base
    reference_tip_m: np.ndarray | None = None    # (frames, 3): the tip where the reference puts it
    node_position_deg: np.ndarray | None = None  # per node of the networks, or None
    node_level: np.ndarray | None = None
    diverged: str | None = None                  # why the run stopped early (Status.why), or None
    status: Status = Status.ENDED                # ENDED, or the Status that stopped it early
    interrupted: bool = False                    # stopped by the user (simulate's stop)
    final_estimates: list[dict] = field(default_factory=list)  # per motor: f̂_p on a grid
    estimate_t_s: np.ndarray | None = None       # times of estimate_V, every second
    estimate_V: np.ndarray | None = None         # (frames, 2, grid): f̂_p over time, V

    @property
    def duration(self) -> float:
        return float(self.t_s[-1] + self.config.sim.ctrl_dt) if len(self.t_s) else 0.0


def _estimate_grid(points: int = 360) -> np.ndarray:
    return np.linspace(0.0, 2.0 * math.pi, points, endpoint=False)


@dataclass
class Parts:
    """Everything a run steps, reset and seeded, in the order the loop uses the one rng."""

    config: Config
    controller: str | None
    rng: np.random.Generator
    plant: Plant
    ctrls: list[Controller]                 # motors 1 and 2
    refs: list[ReferenceModel]
    encoder: Encoder
    faults: Faults
    geometry: FiveBarGeometry
    meas: np.ndarray                        # what sense writes each sample (loop_layout's offsets)
    python: PythonLoop | None = None        # the Python controller, if the run has one
    advance_entry: Callable | None = None   # advance compiled for this run's types (compiled_advance)


def references(config: Config, geometry: FiveBarGeometry) -> list[ReferenceModel]:
    """Both motors' reference models: the triangle (motor 2 mirrored) or a tip path."""
    sim, p, ref = config.sim, config.plant, config.reference
    if ref.kind == "tip-path":
        tables = motor_tables(ref.path, geometry, p.gear_ratio, sim.ctrl_dt)
        return [ReferenceModel(ref, sim.ctrl_dt, p.encoder_counts, 1.0, tab) for tab in tables]
    signs = (1.0, -1.0 if ref.mirror_motor_2 else 1.0)
    return [ReferenceModel(ref, sim.ctrl_dt, p.encoder_counts, s) for s in signs]


def check_runs(configs: Iterable[Config]) -> None:
    """Raise, without simulating, the ConfigError that building a run of any of ``configs``
    would: a file it names that is not a readable regular file, a path CSV that is not
    points, a tip path out of the workspace, a friction profile below zero. An experiment
    calls it before it writes anything; each distinct plant and reference is built once."""
    seen = set()
    for config in configs:
        sim = {**to_dict(config.sim), "seed": 0, "duration": 0.0}
        what = json.dumps([to_dict(config.plant), to_dict(config.friction),
                           to_dict(config.reference), sim, config.file_digests()], sort_keys=True)
        if what not in seen:
            seen.add(what)
            plant = Plant(config.plant, config.friction, config.sim)
            references(config, FiveBarGeometry(plant.model, plant.ids.tip_site))


def build(config: Config, controller: str | None, plant: Plant | None = None,
          source_file: Path | None = None) -> Parts:
    """The parts of a run of ``controller``, reset and seeded from ``config.sim.seed``.

    Args:
        config: the checked configuration (``load_config``).
        controller: a built-in's name (``CONTROLLERS``), a Python controller
            (``file.py:Class``, ``module:Class``, an entry point); None: slots whose volts are
            set from outside (the Gymnasium environment).
        plant: one built from the same config, reset and reused (a viewer that holds its
            MuJoCo model and data); None: built here.
        source_file: as for ``simulate``.

    Returns:
        The ``Parts`` (plant, both motors' controllers and references, encoder, faults, the
        one Generator) that ``loop_inputs`` bundles for the compiled loop.

    Raises:
        UnknownNameError: an unknown built-in controller (the message lists them).
        ConfigError: a Python controller that cannot be loaded, a file the config names
            that cannot be read, a tip path out of the workspace.
    """
    sim, p = config.sim, config.plant
    rng = np.random.default_rng(sim.seed)
    plant = plant or Plant(p, config.friction, sim)
    plant.reset(rng)
    python = None
    if controller is None or is_python_controller(controller):
        ctrls = [PythonMotor(), PythonMotor()]
        if controller is not None:
            python = PythonLoop(controller, config, ctrls, rng.spawn(1)[0], source_file)
    else:
        ctrls = [make_controller(controller, config, motor) for motor in (1, 2)]
        for c in ctrls:
            c.reset(rng)
    geometry = FiveBarGeometry(plant.model, plant.ids.tip_site)
    refs = references(config, geometry)
    encoder = Encoder(p.encoder_counts, sim.ctrl_dt, p.velocity_switch_counts,
                      p.velocity_timeout)
    encoder.reset(plant.q_motor.copy())
    faults = Faults(config.faults)
    faults.reset()
    meas = python.meas if python else np.zeros(MEAS_SIZE)
    return Parts(config, controller, rng, plant, ctrls, refs, encoder, faults, geometry, meas, python)


def log_arrays(parts: Parts, steps: int) -> LogArrays:
    """What a run of ``steps`` samples records, preallocated."""
    dt, net = parts.plant.sim.ctrl_dt, parts.ctrls[0].network
    n = net.n if net is not None else 0
    every = np.array([max(1, int(round(period / dt))) for period in (SNAPSHOT_PERIOD_S, ARM_PERIOD_S)],
                     np.int64)
    snaps, frames = (steps - 1) // every[0] + 1, (steps - 1) // every[1] + 1
    return LogArrays(np.zeros((len(SERIES), steps, 2)), np.zeros(steps), every,
                     np.zeros((snaps, 2)), np.zeros((snaps, 2, n)), np.zeros((snaps, 2, n), bool),
                     np.array([parts.plant.model.body(b).id for b in ARM_BODIES], np.int64),
                     np.zeros((frames, len(ARM_BODIES), 3)), np.zeros(2, np.int64))


def loop_inputs(parts: Parts, log: LogArrays) -> LoopInputs:
    """What ``sim.loop.advance`` runs the parts' run on, recording into ``log``."""
    sim, p, python = parts.plant.sim, parts.plant.params, parts.python
    return LoopInputs(
        mj_step=MJ_STEP, callback=python.callback if python else NO_CALLBACK,
        python=python is not None, dt=sim.ctrl_dt, counts_per_rad=p.counts_per_rad,
        max_gap=sim.max_loop_gap, plant=parts.plant.arrays, encoder=parts.encoder.arrays,
        faults=parts.faults.arrays, ref_coef=tuple(r.coef for r in parts.refs),
        ref_table=tuple(r.table for r in parts.refs), ref_state=tuple(r.state for r in parts.refs),
        ctrls=tuple(c.arrays for c in parts.ctrls),
        motors=tuple(MotorLog(c.arrays.state, c.arrays.net.c0, c.arrays.net.weights, c.arrays.net.active,
                              c.arrays.rule.kind) for c in parts.ctrls),
        log=log, meas=parts.meas, rng=parts.rng)


def advance_parts(parts: Parts, log: LogArrays, k: int, end: int) -> tuple[int, int, int]:
    """Samples k … end − 1 of a run (``sim.loop.advance``), the networks' event buffers
    emptied as often as needed: (next k, Status.ENDED or why it stopped, detail)."""
    status, loop = Status.DRAIN, loop_inputs(parts, log)
    if parts.advance_entry is None:               # the bundle's types are the run's: typed once
        parts.advance_entry = compiled_advance(loop)
    while status == Status.DRAIN:
        with profiler_off():
            k, status, detail = parts.advance_entry(loop, k, end)
        for c in parts.ctrls:
            if c.network is not None:
                c.network.drain()
    return k, status, detail


def simulate(config: Config, controller: str, stop: Callable[[], bool] | None = None,
             on_chunk: Callable[[Run], None] | None = None, chunk_s: float | None = None,
             source_file: Path | None = None) -> Run:
    """Run ``controller`` on both motors for ``config.sim.duration`` seconds.

    The results depend on neither ``stop`` nor ``on_chunk`` nor the chunk, bit for bit: the
    compiled loop keeps all its state in the parts' arrays. A Python controller's run stops
    at the sample under way on SIGINT or SIGTERM (``hdsim.signals``).

    Args:
        config: the checked configuration (``load_config``).
        controller: as ``build``'s (not None).
        stop: asked every ``chunk_s`` simulated seconds, or every CHUNK_SUBSTEPS physics
            substeps if that is sooner; once it says True the run ends there, marked
            interrupted, with every sample simulated so far.
        on_chunk: given the Run so far after every chunk (a live viewer).
        chunk_s: simulated seconds per call of the compiled loop (default CHUNK_S).
        source_file: the file a ``file.py:Class`` controller name stands for, resolved
            where the name was given (``python_api.file_spec_path``).

    Returns:
        The ``Run``: ``t_s`` (steps,), ``series[name]`` (steps, 2) per motor, events,
        snapshots, the arm's frames; ``status`` and ``diverged`` say if and why it stopped
        early (a divergence is a result, not an exception), ``interrupted`` if ``stop`` did.

    Raises:
        UnknownNameError, ConfigError: as ``build``.
        KeyboardInterrupt: a Python controller's run stopped by a signal without ``stop``.
    """
    sim = config.sim
    parts = build(config, controller, source_file=source_file)
    steps = int(round(sim.duration / sim.ctrl_dt))
    log = log_arrays(parts, steps)
    chunk = max(1, min(int(round((chunk_s or CHUNK_S) / sim.ctrl_dt)), CHUNK_SUBSTEPS // sim.n_substeps))
    k, status, detail, interrupted = 0, Status.ENDED, 0, False
    while k < steps:
        if stop is not None and stop():
            interrupted = True
            break
        k, status, detail = advance_parts(parts, log, k, min(k + chunk, steps))
        if status != Status.ENDED:
            break
        if on_chunk is not None and k < steps:
            on_chunk(assemble(parts, log, k, None))
    diverged, done, stopped = None, k, Status.ENDED
    if parts.python is not None and parts.python.interrupted:
        if stop is None:
            raise KeyboardInterrupt
        interrupted = True
    elif status == Status.CONTROLLER_ERROR:
        diverged = f"t = {_time(k * sim.ctrl_dt, sim.ctrl_dt)} s: {parts.python.error}"
        stopped = status
    elif status != Status.ENDED:
        stopped = status
        diverged = f"t = {_time((k - 1) * sim.ctrl_dt + sim.ctrl_dt, sim.ctrl_dt)} s: " + status.why(
            detail, log.gap[k - 1], sim.max_loop_gap)
        done = k - 1 if status == Status.NON_FINITE else k     # keep finite samples only
    return assemble(parts, log, done, diverged, interrupted, stopped)


def assemble(parts: Parts, log: LogArrays, done: int, diverged: str | None,
             interrupted: bool = False, status: Status = Status.ENDED) -> Run:
    """The Run of the first ``done`` samples in ``log``."""
    config, plant = parts.config, parts.plant
    sim, p = config.sim, config.plant
    networks = [c.network for c in parts.ctrls]
    has_net = networks[0] is not None
    every = log.every
    n_snaps, n_frames = log.counts
    snapshots = [{"t_s": i * every[0] * sim.ctrl_dt, "active": log.snap_active[i],
                  "weights": log.snap_weights[i], "c0": log.snap_c0[i]}
                 for i in range(n_snaps)] if has_net else []
    arm_t = (np.arange(n_frames) * every[1]) * sim.ctrl_dt + sim.ctrl_dt
    run = Run(controller=parts.controller, seed=sim.seed, config=config,
              t_s=np.arange(done) * sim.ctrl_dt,
              series={name: log.series[i, :done] for i, name in enumerate(SERIES)},
              loop_gap_m=log.gap[:done], events=[n.events if n else [] for n in networks],
              snapshots=snapshots, diverged=diverged, status=status, interrupted=interrupted,
              arm_t_s=arm_t,
              arm_xyz_m=log.arm_xyz[:n_frames])
    cpr = p.counts_per_rad
    frame_samples = (arm_t / sim.ctrl_dt).round().astype(int) - 1
    reference_link = log.series[SERIES.index("x_m_counts"), frame_samples] / (cpr * p.gear_ratio)
    run.reference_tip_m = parts.geometry.fk(reference_link)  # q_l = q_m/N
    if has_net:
        basis = networks[0].basis
        run.node_position_deg = basis.position_deg
        run.node_level = basis.level
        grid = _estimate_grid()
        run.final_estimates = [{"q_rad": grid, "f_hat_V": n.estimate(grid),
                                "f_true_V": plant.friction.profile(grid)} for n in networks]
        psi = basis.evaluate(grid)                                   # (grid, nodes)
        kept = snapshots[::max(1, int(round(ESTIMATE_PERIOD_S / SNAPSHOT_PERIOD_S)))]
        run.estimate_t_s = np.array([sn["t_s"] for sn in kept])
        run.estimate_V = np.array([[sn["c0"][j] + psi @ (sn["weights"][j] * sn["active"][j])
                                    for j in range(2)] for sn in kept])  # eq (9) on the grid
    return run


def _time(t_s: float, dt: float) -> str:
    """t in s with the decimals of the sample time (at least 3): 0.101, 0.00012."""
    return f"{t_s:.{max(3, math.ceil(-math.log10(dt) - 1e-9))}f}"
