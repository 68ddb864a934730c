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

import mujoco
import numpy as np

from hdsim.friction import FrictionModel, FrictionParams, make_friction
from hdsim.params import ConfigError, bounded, positive
from hdsim.plant.model import load_model, loop_gap
from hdsim.plant.params import PlantParams


@dataclass(frozen=True)
class SimParams:
    sim_dt: float = bounded(0.00025, lo=1e-6, hi=0.01)  # s, physics substep
    ctrl_dt: float = bounded(0.001, lo=1e-5, hi=0.1)    # s, control sample (6.2.4)
    duration: float = bounded(120.0, lo=0.0, hi=3600.0, lo_open=True)  # s, run length (6.3)
    seed: int = bounded(0, lo=0)        # seeds the one numpy Generator of a run
    max_loop_gap: float = positive(1e-4)  # m, loop gap that stops a run as diverged

    def check(self, prefix: str = "sim") -> None:
        ratio = self.ctrl_dt / self.sim_dt
        if abs(ratio - round(ratio)) > 1e-9 or not 1 <= round(ratio) <= 1000:
            raise ConfigError(
                f"config key '{prefix}.ctrl_dt': must be 1 to 1000 whole multiples of sim_dt "
                f"({self.ctrl_dt} / {self.sim_dt} = {ratio:g})"
            )

    @property
    def n_substeps(self) -> int:
        return int(round(self.ctrl_dt / self.sim_dt))


class Plant:
    """Two harmonic-drive joints of the five-bar. ``step(u)`` advances one control period."""

    def __init__(self, params: PlantParams, friction: FrictionParams, sim: SimParams):
        self.params = params
        self.sim = sim
        self.model, self.ids = load_model(params)
        self.model.opt.timestep = sim.sim_dt
        self.data = mujoco.MjData(self.model)
        self.friction: FrictionModel = make_friction(friction, params.volt_to_torque)
        p = params
        self._dac_lsb = 2.0 * p.dac_limit / 2**p.dac_bits
        self._noise_a = math.exp(-2.0 * math.pi * p.brush_noise_bandwidth * sim.ctrl_dt)
        self._noise_b = p.brush_noise_std * math.sqrt(1.0 - self._noise_a**2)

    def reset(self, rng: np.random.Generator) -> None:
        mujoco.mj_resetData(self.model, self.data)
        mujoco.mj_forward(self.model, self.data)
        self.rng = rng
        self.rho = self.params.brush_noise_std * rng.standard_normal(2)
        self.resistance_scale = np.ones(2)      # a resistance-step fault changes it
        self.friction.reset(rng)
        self.v_applied = np.zeros(2)
        self._write_electrics()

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
        return self.params.resistance * self.resistance_scale * (1.0 + self.rho)

    def loop_gap(self) -> float:
        return loop_gap(self.data, self.ids)

    # -- input chain ---------------------------------------------------------------------
    def _dac1(self, u: float) -> float:
        lim, lsb = self.params.dac_limit, self._dac_lsb
        return round(min(max(u, -lim), lim) / lsb) * lsb

    def _amp1(self, v_dac: float) -> float:
        p = self.params
        return min(max(p.amplifier_gain * v_dac, -p.amplifier_limit), p.amplifier_limit)

    def dac(self, u: np.ndarray) -> np.ndarray:
        """DAC: clip to ±dac_limit and quantize to dac_bits (6.1)."""
        return np.array([self._dac1(float(x)) for x in np.atleast_1d(u)])

    def amplifier(self, v_dac: np.ndarray) -> np.ndarray:
        """Gain 3, saturating at ±22.76 V (6.1)."""
        return np.array([self._amp1(float(x)) for x in np.atleast_1d(v_dac)])

    def _write_electrics(self) -> None:
        p, m, ids = self.params, self.model, self.ids
        for j in range(2):
            r = p.resistance * self.resistance_scale[j] * (1.0 + self.rho[j])
            m.actuator_gainprm[ids.actuator[j], 0] = p.torque_constant / r          # eq (2): K_m/R
            m.dof_damping[ids.rotor_dof[j]] = (p.viscous_friction
                                               + p.torque_constant * p.back_emf_constant / r)

    def step(self, u_dac: np.ndarray) -> None:
        """Hold the DAC voltages u_dac (V) for one control period and integrate the physics."""
        m, d, ids = self.model, self.data, self.ids
        for j in range(2):
            self.v_applied[j] = self._amp1(self._dac1(float(u_dac[j])))
            d.ctrl[ids.actuator[j]] = self.v_applied[j]
        self._write_electrics()
        m.dof_frictionloss[ids.rotor_dof] = self.friction.frictionloss(self.q_motor,
                                                                        self.v_motor)
        if self.friction.per_substep:
            for _ in range(self.sim.n_substeps):
                d.qfrc_applied[ids.rotor_dof] = self.friction.substep_torque(
                    self.q_motor, self.v_motor, self.sim.sim_dt)
                mujoco.mj_step(m, d)
        else:
            mujoco.mj_step(m, d, nstep=self.sim.n_substeps)
        # band-limited brush-resistance noise ρ (first-order, seeded), kept so R > 0
        xi = self.rng.standard_normal(2)
        for j in range(2):
            self.rho[j] = min(max(self._noise_a * self.rho[j] + self._noise_b * xi[j], -0.5), 0.5)
