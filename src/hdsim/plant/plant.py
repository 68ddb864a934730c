"""The harmonic-drive plant: five-bar in MuJoCo plus motor electrics, amplifier, DAC,
brush-resistance noise and friction, held constant over each control period (ZOH, 6.2.4).

Per control period the DC-motor model (eq 2),
    J_m q̈_m = −T_f − (K_m K_b/R) q̇_m + (K_m/R) v_a − τ_s/N,
is written into MuJoCo's native elements: the actuator gain K_m/R, the rotor dof damping
b + K_m K_b/R (integrated implicitly), the friction constraint level f_p(q_m); τ_s comes
from the flexspline tendon. R = R_0(1 + ρ(t)) with ρ a seeded band-limited process (2.3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np

from hdsim.friction import FrictionModel, FrictionParams, make_friction
from hdsim.friction.models import LUGRE, SIGMA_1, friction_level, lugre_torque
from hdsim.jit import kernel
from hdsim.packed import Packed
from hdsim.params import ConfigError, bounded, positive
from hdsim.plant.model import load_model
from hdsim.plant.mujoco_c import MJ_STEP, step_handles
from hdsim.plant.params import PlantParams

PAR = Packed("PlantArrays.par")
DAC_LIMIT = PAR.add("DAC_LIMIT")    # V, the DAC's range ±
DAC_LSB = PAR.add("DAC_LSB")        # V, one DAC step
AMP_GAIN = PAR.add("AMP_GAIN")      # V/V, amplifier
AMP_LIMIT = PAR.add("AMP_LIMIT")    # V, amplifier output ±
R0 = PAR.add("R0")                  # Ω, nominal armature resistance R_0
KM = PAR.add("KM")                  # N·m/A, K_m
KB = PAR.add("KB")                  # V·s/rad, K_b
VISCOUS = PAR.add("VISCOUS")        # N·m·s/rad, b
NOISE_A = PAR.add("NOISE_A")        # 1, per-sample decay of ρ (2.3)
NOISE_B = PAR.add("NOISE_B")        # 1, per-sample innovation scale of ρ (2.3)
SIM_DT = PAR.add("SIM_DT")          # s, physics substep
SUBSTEPS = PAR.add("SUBSTEPS")      # substeps per control period
GEAR = PAR.add("GEAR")              # 1, N
KE_WAVE = PAR.add("KE_WAVE")        # rad at the output, A_2 of the kinematic error
KE_OUTPUT = PAR.add("KE_OUTPUT")    # rad at the output, A_o of the kinematic error
DELAY_BASE = PAR.add("DELAY_BASE")  # s, computation time without a node (6.2.3)
DELAY_PER_NODE = PAR.add("DELAY_PER_NODE")  # s per active node a fuzzy algorithm judges (6.2.3)
DELAY_PER_NETWORK_NODE = PAR.add("DELAY_PER_NETWORK_NODE")  # s per active node no fuzzy algorithm judges
CTRL_DT = PAR.add("CTRL_DT")        # s, control period
IDS = Packed("PlantArrays.ids")     # MuJoCo ids (int64)
ROTOR_QPOS = IDS.add("ROTOR_QPOS", 2)   # qpos address of each rotor
ROTOR_DOF = IDS.add("ROTOR_DOF", 2)     # dof address of each rotor
ACTUATOR = IDS.add("ACTUATOR", 2)       # actuator of each motor
TIP = IDS.add("TIP")                    # the loop's two tip sites
TIP_2 = IDS.add("TIP_2")
END_EFFECTOR = IDS.add("END_EFFECTOR")  # the payload body
FLEXSPLINE = IDS.add("FLEXSPLINE", 2)   # the flexspline tendon of each joint
RHO_LIMIT = 0.5   # |ρ| bound that keeps R > 0


@dataclass(frozen=True)
class SimParams:
    sim_dt: float = bounded(0.00025, lo=1e-6, hi=0.01)  # s, physics substep
    ctrl_dt: float = bounded(0.001, lo=1e-5, hi=0.1)    # s, control sample (6.2.4)
    duration: float = bounded(120.0, lo=0.0, hi=3600.0, lo_open=True)  # s, run length (6.3)
    seed: int = bounded(0, lo=0, hi=2**32 - 1)  # seeds the one numpy Generator of a run
    max_loop_gap: float = positive(1e-4, hi=0.01)  # m, loop gap that stops a run as diverged
    # the computation time from encoder read to DAC update (6.2.3): a base plus a time per
    # node present in the motor's network (docs/MODEL.md, "Calculation time")
    # s, the base without a node: timer, MultiQ I/O, eqs 24–29 (an estimate, not measured)
    compute_delay: float = bounded(2e-5, lo=0.0, hi=0.1)
    # s per active node of a fuzzy rule (its weight, its term of eq 9 and FA2's inference):
    # 6.2.3's "about 50 nodes in 1000us" less the base, per node
    compute_per_node: float = bounded(1.96e-5, lo=0.0, hi=0.01)
    # s per active node of a rule without a fuzzy algorithm per node (Sanner's, static): the
    # weight and eq 9's term alone, 0.36 % of compute_per_node, the network's share of a
    # fuzzy node measured by bench/bench_node_cost.py (6.2.3's three parts)
    compute_per_network_node: float = bounded(7.1e-8, lo=0.0, hi=0.01)

    def check(self, prefix: str = "sim") -> None:
        ratio = self.ctrl_dt / self.sim_dt
        if abs(ratio - round(ratio)) > 1e-9 or not 1 <= round(ratio) <= 1000:
            raise ConfigError(
                f"config key '{prefix}.ctrl_dt': must be 1 to 1000 whole multiples of sim_dt "
                f"({self.ctrl_dt} / {self.sim_dt} = {ratio:g})"
            )
        if self.compute_delay > self.ctrl_dt * (1 + 1e-9):
            raise ConfigError(
                f"config key '{prefix}.compute_delay': must be from 0 to ctrl_dt "
                f"({self.ctrl_dt:g} s), got {self.compute_delay:g}"
            )

    @property
    def n_substeps(self) -> int:
        return int(round(self.ctrl_dt / self.sim_dt))

    def delay_s(self, nodes: int, network_nodes: int = 0) -> float:
        """Encoder read → DAC update (s) of a controller with ``nodes`` active nodes that a
        fuzzy algorithm judges and ``network_nodes`` that none does (6.2.3)."""
        return (self.compute_delay + self.compute_per_node * nodes
                + self.compute_per_network_node * network_nodes)


class PlantArrays(NamedTuple):
    """The plant as the compiled loop sees it: constants, MuJoCo's arrays (views into
    the model and data, so writes reach MuJoCo) and the electrical state."""

    par: np.ndarray              # PAR's fields
    ids: np.ndarray              # int64, IDS's fields
    handles: np.ndarray          # int64: the mjModel* and mjData* that mj_step takes
    qpos: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray
    qfrc_applied: np.ndarray
    gainprm: np.ndarray          # actuator_gainprm (nu, 10)
    dof_damping: np.ndarray
    dof_frictionloss: np.ndarray
    body_mass: np.ndarray
    lengthspring: np.ndarray     # tendon_lengthspring (ntendon, 2): the kinematic error's shift
    site_xpos: np.ndarray
    xpos: np.ndarray
    warnings: np.ndarray         # int32: MuJoCo's warning counters
    rho: np.ndarray              # (2,) brush-resistance deviation ρ
    resistance_scale: np.ndarray  # (2,) a resistance-step fault changes it
    v_applied: np.ndarray        # (2,) amplifier output, V, at the end of the period
    u_held: np.ndarray           # (2,) DAC command at the DAC when the period starts, V
    pending_u: np.ndarray        # (2,) a computed command not yet at the DAC, V
    pending_s: np.ndarray        # (2,) when it gets there, s after the period's start (inf: none)
    friction: tuple              # FrictionArrays


class Plant:
    """Two harmonic-drive joints of the five-bar. ``step(u)`` advances one control period."""

    def __init__(self, params: PlantParams, friction: FrictionParams, sim: SimParams,
                 bench: bool = False):
        self.params = params
        self.sim = sim
        self.model, self.ids = load_model(params, bench=bench)
        self.model.opt.timestep = sim.sim_dt
        self.data = mujoco.MjData(self.model)
        self.friction: FrictionModel = make_friction(friction, params.volt_to_torque,
                                                     params.gear_ratio)
        p, m, d, ids = params, self.model, self.data, self.ids
        noise_a = math.exp(-2.0 * math.pi * p.brush_noise_bandwidth * sim.ctrl_dt)
        par = PAR.pack(
            DAC_LIMIT=p.dac_limit, DAC_LSB=2.0 * p.dac_limit / 2**p.dac_bits,
            AMP_GAIN=p.amplifier_gain, AMP_LIMIT=p.amplifier_limit, R0=p.resistance,
            KM=p.torque_constant, KB=p.back_emf_constant, VISCOUS=p.viscous_friction,
            NOISE_A=noise_a, NOISE_B=p.brush_noise_std * math.sqrt(1.0 - noise_a**2),
            SIM_DT=sim.sim_dt, SUBSTEPS=sim.n_substeps, DELAY_BASE=sim.compute_delay,
            DELAY_PER_NODE=sim.compute_per_node,
            DELAY_PER_NETWORK_NODE=sim.compute_per_network_node, CTRL_DT=sim.ctrl_dt,
            GEAR=p.gear_ratio, KE_WAVE=p.kinematic_error_wave, KE_OUTPUT=p.kinematic_error_output)
        index = IDS.pack(np.int64, ROTOR_QPOS=ids.rotor_qpos, ROTOR_DOF=ids.rotor_dof,
                         ACTUATOR=ids.actuator, TIP=ids.tip_site, TIP_2=ids.tip_2_site,
                         END_EFFECTOR=m.body("end_effector").id,
                         FLEXSPLINE=np.array([m.tendon(f"flexspline_{i}").id for i in (1, 2)]))
        self.arrays = PlantArrays(
            par, index,
            step_handles(self, m, d), d.qpos, d.qvel, d.ctrl,
            d.qfrc_applied, m.actuator_gainprm, m.dof_damping, m.dof_frictionloss, m.body_mass,
            m.tendon_lengthspring, d.site_xpos, d.xpos, d.warning.number, np.zeros(2), np.ones(2),
            np.zeros(2), np.zeros(2), np.zeros(2), np.full(2, np.inf), self.friction.arrays)

    def reset(self, rng: np.random.Generator) -> None:
        mujoco.mj_resetData(self.model, self.data)
        mujoco.mj_forward(self.model, self.data)
        self.rng = rng
        a = self.arrays
        a.rho[:] = self.params.brush_noise_std * rng.standard_normal(2)
        a.resistance_scale[:] = 1.0
        a.v_applied[:] = 0.0
        a.u_held[:] = 0.0
        a.pending_u[:] = 0.0
        a.pending_s[:] = np.inf
        self.friction.reset(rng)
        write_electrics(a)

    # -- state -------------------------------------------------------------------------
    @property
    def q_motor(self) -> np.ndarray:
        return self.data.qpos[self.ids.rotor_qpos]

    @property
    def v_motor(self) -> np.ndarray:
        return self.data.qvel[self.ids.rotor_dof]

    @property
    def q_link(self) -> np.ndarray:
        return self.data.qpos[self.ids.link_qpos]

    @property
    def resistance(self) -> np.ndarray:
        return resistances(self.arrays)

    def loop_gap(self) -> float:
        return loop_gap(self.arrays)

    # -- input chain ---------------------------------------------------------------------
    def dac(self, u: np.ndarray) -> np.ndarray:
        """DAC: clip to ±dac_limit and quantize to dac_bits (6.1)."""
        return np.array([dac(self.arrays.par, float(x)) for x in np.atleast_1d(u)])

    def amplifier(self, v_dac: np.ndarray) -> np.ndarray:
        """Gain 3, saturating at ±22.76 V (6.1)."""
        return np.array([amplifier(self.arrays.par, float(x)) for x in np.atleast_1d(v_dac)])

    def step(self, u_dac: np.ndarray, nodes: tuple[int, int] = (0, 0),
             network_nodes: tuple[int, int] = (0, 0)) -> None:
        """One control period: the DAC voltages u_dac (V), computed by controllers with
        ``nodes`` active nodes judged by a fuzzy algorithm and ``network_nodes`` judged by
        none, reach the DAC after their computation time (``schedule``; a motor still
        computing keeps its command), with the physics integrated."""
        u = np.asarray(u_dac, float)
        for j in range(2):
            if not busy(self.arrays, j):
                schedule(self.arrays, j, float(u[j]), nodes[j], network_nodes[j])
        plant_step(MJ_STEP, self.arrays, self.rng)


@kernel
def dac(par, u: float) -> float:
    """The MultiQ D/A (6.1): u (V) clipped to ±dac_limit and quantized to dac_bits."""
    lim, lsb = par[DAC_LIMIT], par[DAC_LSB]
    return round(min(max(u, -lim), lim) / lsb) * lsb


@kernel
def amplifier(par, v_dac: float) -> float:
    """The amplifier (6.1): gain 3, saturating at ±22.76 V."""
    return min(max(par[AMP_GAIN] * v_dac, -par[AMP_LIMIT]), par[AMP_LIMIT])


@kernel
def resistances(pl: PlantArrays) -> np.ndarray:
    """R = R_0 · scale · (1 + ρ) of both motors, Ω (2.3)."""
    return pl.par[R0] * pl.resistance_scale * (1.0 + pl.rho)


@kernel
def write_electrics(pl: PlantArrays) -> None:
    """Eq (2) in MuJoCo's elements: actuator gain K_m/R, rotor damping b + K_m K_b/R, and
    with LuGre its bristles' σ1 q̇ (integrated implicitly; ``friction.models.LuGre``)."""
    p = pl.par
    bristles = pl.friction.par[SIGMA_1] if pl.friction.kind == LUGRE else 0.0
    for j in range(2):
        r = p[R0] * pl.resistance_scale[j] * (1.0 + pl.rho[j])
        pl.gainprm[pl.ids[ACTUATOR + j], 0] = p[KM] / r                     # eq (2): K_m/R
        pl.dof_damping[pl.ids[ROTOR_DOF + j]] = p[VISCOUS] + p[KM] * p[KB] / r + bristles


@kernel
def _rotor_state(pl: PlantArrays, q, v) -> None:
    for j in range(2):
        q[j] = pl.qpos[pl.ids[ROTOR_QPOS + j]]
        v[j] = pl.qvel[pl.ids[ROTOR_DOF + j]]


@kernel
def busy(pl: PlantArrays, j: int) -> bool:
    """Motor j's last computation has not reached the DAC when this period starts: it took
    longer than a period (6.2.3), so the sample is missed and its command held one more."""
    return pl.pending_s[j] < math.inf


@kernel
def schedule(pl: PlantArrays, j: int, u: float, nodes: int, network_nodes: int) -> None:
    """Motor j's command u (V), computed from this sample's reading by a controller with
    ``nodes`` active nodes a fuzzy algorithm judges and ``network_nodes`` none judges,
    reaches the DAC base + per-node·nodes + per-network-node·network_nodes s later (6.2.3)."""
    pl.pending_u[j] = u
    pl.pending_s[j] = (pl.par[DELAY_BASE] + pl.par[DELAY_PER_NODE] * nodes
                       + pl.par[DELAY_PER_NETWORK_NODE] * network_nodes)


@kernel(inline=True)
def _command(pl: PlantArrays, i: int) -> None:
    """DAC and amplifier (6.1) onto MuJoCo's controls for substep i: the held command until
    the pending one arrives, both weighted by their time in a substep where it arrives (its
    impulse exact, the torque being linear in the applied voltage over one substep)."""
    h = pl.par[SIM_DT]
    t0, t1 = i * h, (i + 1) * h
    for j in range(2):
        old = amplifier(pl.par, dac(pl.par, pl.u_held[j]))
        arrive = pl.pending_s[j]
        if arrive <= t0 + 1e-9 * h:
            v = amplifier(pl.par, dac(pl.par, pl.pending_u[j]))
        elif arrive >= t1 - 1e-9 * h:
            v = old
        else:
            new = amplifier(pl.par, dac(pl.par, pl.pending_u[j]))
            v = ((arrive - t0) * old + (t1 - arrive) * new) / h
        pl.v_applied[j] = v
        pl.ctrl[pl.ids[ACTUATOR + j]] = v


@kernel(inline=True)
def plant_step(mj_step, pl: PlantArrays, rng) -> None:
    """One control period: each motor's held command until its pending one (``schedule``)
    reaches the DAC, through the input chain, friction and MuJoCo substeps, then the next
    brush-noise sample. A command due after the period stays pending (``busy``) into the
    next. ``mj_step`` is MuJoCo's C function (``MJ_STEP``)."""
    p, ids = pl.par, pl.ids
    write_electrics(pl)
    q, v, level = np.empty(2), np.empty(2), np.empty(2)
    _rotor_state(pl, q, v)
    friction_level(pl.friction, q, v, level)
    for j in range(2):
        pl.dof_frictionloss[ids[ROTOR_DOF + j]] = level[j]
    if p[KE_WAVE] != 0.0 or p[KE_OUTPUT] != 0.0:
        kinematic_error(pl, q)
    model, data = pl.handles[0], pl.handles[1]
    for i in range(int(p[SUBSTEPS])):
        _command(pl, i)
        if pl.friction.kind == LUGRE:
            _rotor_state(pl, q, v)
            lugre_torque(pl.friction, q, v, p[SIM_DT], level)
            for j in range(2):
                pl.qfrc_applied[ids[ROTOR_DOF + j]] = level[j]
        mj_step(model, data)
    period = p[CTRL_DT]
    for j in range(2):
        if pl.pending_s[j] <= period * (1.0 + 1e-9):
            pl.u_held[j] = pl.pending_u[j]            # at the DAC from now on
            pl.pending_s[j] = math.inf
        else:
            pl.pending_s[j] -= period                 # still computing (6.2.3)
    pl.friction.clock[0] += period                    # the warm-up's time (friction.warmup_*)
    # band-limited brush-resistance noise ρ (first-order, seeded), kept so R > 0
    xi = rng.standard_normal(2)
    for j in range(2):
        rho = p[NOISE_A] * pl.rho[j] + p[NOISE_B] * xi[j]
        pl.rho[j] = min(max(rho, -RHO_LIMIT), RHO_LIMIT)


@kernel
def kinematic_error(pl: PlantArrays, q) -> None:
    """The kinematic error (2.1.1) at the motor angles q (rad) for the next control period:
    the flexspline twists by q_m/N + θ_ke − q_l, θ_ke = A_2 sin(2 q_m) + A_o sin(q_m/N), so
    its tendon (L = q_m/N − q_l) springs about L_0 = −θ_ke (its damping stays on L̇)."""
    p = pl.par
    for j in range(2):
        theta = p[KE_WAVE] * math.sin(2.0 * q[j]) + p[KE_OUTPUT] * math.sin(q[j] / p[GEAR])
        pl.lengthspring[pl.ids[FLEXSPLINE + j], 0] = -theta
        pl.lengthspring[pl.ids[FLEXSPLINE + j], 1] = -theta


@kernel
def loop_gap(pl: PlantArrays) -> float:
    """Distance (m) between the two distal tips that the loop constraint joins, as of the
    last kinematics MuJoCo computed (the start of the last substep)."""
    a, b = pl.site_xpos[pl.ids[TIP]], pl.site_xpos[pl.ids[TIP_2]]
    return math.sqrt((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2)
