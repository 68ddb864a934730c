"""The 1 kHz control loop over the plant: one controller per motor, ZOH, physics substeps.

``simulate`` returns a ``Run`` holding the time series of SPEC section 6, the node events
and periodic network snapshots. A non-finite state, a loop gap past tolerance or a MuJoCo
warning stops the run at once; the run keeps what it had and says why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from hdsim.catalog import make_controller
from hdsim.config import Config
from hdsim.controllers.reference import ReferenceModel
from hdsim.plant import Encoder, Plant
from hdsim.plant.faults import Faults
from hdsim.plant.model import FiveBarGeometry

SERIES = ("e_counts", "u_V", "u_k_V", "u_a_V", "u_sl_V", "m", "n_nodes", "x_counts",
          "x_m_counts", "q_m_rad", "v_est_rad_s", "v_true_rad_s", "resistance_ohm")
SNAPSHOT_PERIOD_S = 0.1
ESTIMATE_PERIOD_S = 1.0
ARM_PERIOD_S = 0.05
ARM_BODIES = ("link_1", "distal_1", "end_effector", "distal_2", "link_2")  # the arm's polyline


@dataclass
class Run:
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
    diverged: str | None = None                  # why the run stopped early, or None
    final_estimates: list[dict] = field(default_factory=list)  # per motor: f̂_p on a grid
    estimate_t_s: np.ndarray | None = None       # times of estimate_V, every second
    estimate_V: np.ndarray | None = None         # (frames, 2, grid): f̂_p over time, V

    @property
    def duration(self) -> float:
        return float(self.t_s[-1] + self.config.sim.ctrl_dt) if len(self.t_s) else 0.0


def _estimate_grid(points: int = 360) -> np.ndarray:
    return np.linspace(0.0, 2.0 * math.pi, points, endpoint=False)


def simulate(config: Config, controller: str) -> Run:
    """Run ``controller`` on both motors for config.sim.duration seconds."""
    sim, p = config.sim, config.plant
    rng = np.random.default_rng(sim.seed)
    plant = Plant(p, config.friction, sim)
    plant.reset(rng)
    ctrls = [make_controller(controller, config, motor) for motor in (1, 2)]
    for c in ctrls:
        c.reset(rng)
    signs = (1.0, -1.0 if config.reference.mirror_motor_2 else 1.0)
    refs = [ReferenceModel(config.reference, sim.ctrl_dt, p.encoder_counts, s) for s in signs]
    encoder = Encoder(p.encoder_counts, sim.ctrl_dt, p.velocity_switch_counts,
                      p.velocity_timeout)
    encoder.reset(plant.q_motor.copy())
    faults = Faults(config.faults)
    faults.reset()

    steps = int(round(sim.duration / sim.ctrl_dt))
    cpr = p.counts_per_rad
    pitch = 1.0 / cpr
    series = {name: np.zeros((steps, 2)) for name in SERIES}
    t_s = np.arange(steps) * sim.ctrl_dt
    gap = np.zeros(steps)
    snapshots: list[dict] = []
    snap_every = max(1, int(round(SNAPSHOT_PERIOD_S / sim.ctrl_dt)))
    networks = [c.network for c in ctrls]
    has_net = networks[0] is not None
    u = np.zeros(2)
    diverged = None
    done = steps
    arm_ids = [plant.model.body(b).id for b in ARM_BODIES]
    arm_every = max(1, int(round(ARM_PERIOD_S / sim.ctrl_dt)))
    arm_t, arm_xyz = [], []
    for k in range(steps):
        t = k * sim.ctrl_dt
        q_true = plant.q_motor.copy()
        count, vel = faults.sense(t, *encoder.read(q_true, t))
        for j in range(2):
            ref = refs[j].sample(t)
            c = ctrls[j]
            u[j] = c(t, float(count[j]) * pitch, float(vel[j]), ref)
            series["e_counts"][k, j] = count[j] - ref[0] * cpr
            series["x_m_counts"][k, j] = ref[0] * cpr
            series["u_k_V"][k, j], series["u_a_V"][k, j] = c.u_k, c.u_a
            series["u_sl_V"][k, j], series["m"][k, j] = c.u_sl, c.m
            series["n_nodes"][k, j] = networks[j].n_active if has_net else 0
        series["u_V"][k] = u
        series["x_counts"][k] = count
        series["q_m_rad"][k] = q_true
        series["v_est_rad_s"][k] = vel
        series["v_true_rad_s"][k] = plant.v_motor
        series["resistance_ohm"][k] = plant.resistance
        if has_net and k % snap_every == 0:
            snapshots.append({"t_s": t, "active": np.stack([n.active for n in networks]),
                              "weights": np.stack([n.weights for n in networks]),
                              "c0": np.array([n.c0 for n in networks])})
        faults.change_plant(t, plant)
        plant.step(faults.actuate(t, u))
        gap[k] = plant.loop_gap()
        if k % arm_every == 0:
            arm_t.append(t + sim.ctrl_dt)
            arm_xyz.append(plant.data.xpos[arm_ids].copy())
        reason = _divergence(plant, gap[k], sim.max_loop_gap, u, ctrls)
        if reason is not None:
            diverged = f"t = {t + sim.ctrl_dt:.3f} s: {reason}"
            done = k if reason.startswith("non-finite") else k + 1  # keep finite samples only
            break

    run = Run(controller=controller, seed=sim.seed, config=config, t_s=t_s[:done],
              series={n: a[:done] for n, a in series.items()}, loop_gap_m=gap[:done],
              events=[n.events if n else [] for n in networks],
              snapshots=snapshots, diverged=diverged, arm_t_s=np.array(arm_t),
              arm_xyz_m=np.array(arm_xyz).reshape(-1, len(ARM_BODIES), 3))
    frames = (np.array(arm_t) / sim.ctrl_dt).round().astype(int) - 1
    reference_link = series["x_m_counts"][frames] / (cpr * p.gear_ratio)     # q_l = q_m/N
    run.reference_tip_m = FiveBarGeometry(plant.model, plant.ids).tip(reference_link)
    if has_net:
        basis = networks[0].basis
        run.node_position_deg = basis.position_deg
        run.node_level = basis.level
        grid = _estimate_grid()
        run.final_estimates = [{"q_rad": grid, "f_hat_V": n.estimate(grid),
                                "f_true_V": plant.friction.profile(grid)} for n in networks]
        psi = basis.evaluate(grid)                                   # (grid, nodes)
        every = max(1, int(round(ESTIMATE_PERIOD_S / SNAPSHOT_PERIOD_S)))
        kept = snapshots[::every]
        run.estimate_t_s = np.array([sn["t_s"] for sn in kept])
        run.estimate_V = np.array([[sn["c0"][j] + psi @ (sn["weights"][j] * sn["active"][j])
                                    for j in range(2)] for sn in kept])  # eq (9) on the grid
    return run


def _divergence(plant: Plant, gap: float, max_gap: float, u: np.ndarray, ctrls) -> str | None:
    d = plant.data
    parts = sum(c.u_k + c.u_a + c.u_sl for c in ctrls)
    if not math.isfinite(float(d.qpos.sum() + d.qvel.sum() + u[0] + u[1] + parts)):
        return "non-finite state, input or controller output"  # NaN and inf spread through sums
    if gap > max_gap:
        return f"loop gap {gap * 1e3:.3f} mm exceeds {max_gap * 1e3:.3f} mm"
    warnings = d.warning.number
    if warnings.any():
        which = int(np.argmax(warnings > 0))
        return f"MuJoCo warning {mujoco.mjtWarning(which).name}"
    return None
