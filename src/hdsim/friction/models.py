"""Motor-side friction models T_f = sign(q̇_m)·f_p(q_m) (+ b q̇_m, in the plant), eq (3).

Each model turns the profile f_p (volts) into MuJoCo inputs for one control period:
a ``frictionloss`` (N·m) for MuJoCo's friction constraint, which sticks without chattering
(true sticking with noslip iterations), and, for LuGre, a torque applied every substep.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hdsim.friction.profiles import Profile, ProfileParams, make_profile
from hdsim.params import ConfigError, bounded, positive
from hdsim.registry import Registry

FRICTION_MODELS: Registry = Registry("friction model")


@dataclass(frozen=True)
class FrictionParams:
    model: str = "coulomb-periodic"                # a name in FRICTION_MODELS
    profile: ProfileParams = field(default_factory=ProfileParams)
    static_ratio: float = bounded(1.03, lo=1.0, hi=3.0)  # F_s / F_c, "about 3 % larger" (2.4)
    stick_velocity: float = positive(1e-3)         # rad/s, |q̇_m| below which the rotor counts as stuck
    stribeck_velocity: float = positive(0.5)       # rad/s, v_s of the Stribeck curve
    lugre_stiffness: float = positive(2.0)         # σ0, N·m/rad, bristle stiffness (motor side)
    lugre_damping: float = bounded(3.0e-3, lo=0.0)  # σ1, N·m·s/rad, bristle damping

    def check(self, prefix: str = "friction") -> None:
        if self.model not in FRICTION_MODELS:
            raise ConfigError(
                f"config key '{prefix}.model': unknown {self.model!r}; "
                f"choices: {', '.join(FRICTION_MODELS.names())}"
            )


class FrictionModel:
    """Base: Coulomb level f_p(q)·3K_m/R_0 handed to MuJoCo's frictionloss."""

    per_substep = False

    def __init__(self, params: FrictionParams, volt_to_torque: float, n_joints: int = 2):
        self.params = params
        self.profile: Profile = make_profile(params.profile)
        self.volt_to_torque = volt_to_torque
        self.n = n_joints

    def reset(self, rng: np.random.Generator) -> None:
        """No random state; kept for the plant-effect interface."""

    def coulomb_torque(self, q: np.ndarray) -> np.ndarray:
        """f_p(q) in N·m at the motor."""
        return self.profile(q) * self.volt_to_torque

    def frictionloss(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Friction-constraint level (N·m) for the next control period."""
        f = self.coulomb_torque(q)
        for j in range(len(f)):                    # static 3 % above Coulomb while stuck (2.4)
            if abs(v[j]) < self.params.stick_velocity:
                f[j] *= self.params.static_ratio
        return f

    def substep_torque(self, q: np.ndarray, v: np.ndarray, dt: float) -> np.ndarray:
        raise NotImplementedError


@FRICTION_MODELS.add("coulomb-periodic")
class CoulombPeriodic(FrictionModel):
    """Eq (3): sign(q̇)·f_p(q), breakaway at static_ratio·f_p(q)."""


@FRICTION_MODELS.add("stribeck")
class Stribeck(FrictionModel):
    """f_p(q)·(1 + (F_s/F_c − 1)·exp(−(q̇/v_s)²)): friction falls from static to Coulomb."""

    def frictionloss(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        p = self.params
        return self.coulomb_torque(q) * (
            1.0 + (p.static_ratio - 1.0) * np.exp(-((v / p.stribeck_velocity) ** 2))
        )


@FRICTION_MODELS.add("lugre")
class LuGre(FrictionModel):
    """LuGre (Canudas de Wit 1995) with g(q̇) the Stribeck curve scaled by f_p(q).

    ż = q̇ − σ0|q̇|z/g, T = σ0 z + σ1 ż. z is advanced exactly for q̇ held over a substep,
    so the stiff bristle state needs no tiny step. Torque is applied every substep.
    """

    per_substep = True

    def reset(self, rng: np.random.Generator) -> None:
        self.z = np.zeros(self.n)

    def frictionloss(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.zeros(self.n)

    def substep_torque(self, q: np.ndarray, v: np.ndarray, dt: float) -> np.ndarray:
        p = self.params
        g = self.coulomb_torque(q) * (
            1.0 + (p.static_ratio - 1.0) * np.exp(-((v / p.stribeck_velocity) ** 2))
        )
        g = np.maximum(g, 1e-12)
        z_ss = np.sign(v) * g / p.lugre_stiffness
        rate = p.lugre_stiffness * np.abs(v) / g
        z_new = np.where(rate > 0, z_ss + (self.z - z_ss) * np.exp(-rate * dt), self.z + v * dt)
        zdot = (z_new - self.z) / dt
        self.z = z_new
        return -(p.lugre_stiffness * z_new + p.lugre_damping * zdot)


def make_friction(params: FrictionParams, volt_to_torque: float) -> FrictionModel:
    return FRICTION_MODELS.get(params.model)(params, volt_to_torque)
