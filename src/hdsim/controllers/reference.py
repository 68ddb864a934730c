"""The triangular reference r (figure 13, 6.2.2) and the reference model (eq 10)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from hdsim.params import bounded, positive


@dataclass(frozen=True)
class ReferenceParams:
    counts_per_sample: float = positive(2.0)   # slope: encoder counts per 1 ms sample (6.2.2)
    amplitude_rev: float = positive(2.0)       # motor revolutions from 0 to the peak
    omega: float = positive(30.0)              # rad/s, ω of the model: k_m/J_m = ω² (eq 10)
    zeta: float = bounded(1.0, lo=0.0, lo_open=True)  # damping: c_m/J_m = 2ζω (eq 10)
    mirror_motor_2: bool = True                # motor 2 runs −r: the tip moves along y


class ReferenceModel:
    """J_m ẍ_m + c_m ẋ_m + k_m x_m = r (eq 10) with J_m = 1, c_m = 2ζω, k_m = ω²,
    discretized exactly for r held over each sample (taken at the sample's midpoint)."""

    def __init__(self, params: ReferenceParams, dt: float, counts_per_rev: int, sign: float):
        self.params = params
        self.dt = dt
        self.sign = sign
        self.slope = params.counts_per_sample / dt * (2.0 * math.pi / counts_per_rev)
        self.amplitude = params.amplitude_rev * 2.0 * math.pi
        w, z = params.omega, params.zeta
        a = np.array([[0.0, 1.0], [-w * w, -2.0 * z * w]])
        b = np.array([0.0, w * w])
        big = np.zeros((3, 3))
        big[:2, :2], big[:2, 2] = a * dt, b * dt
        e = expm(big)
        (self._a00, self._a01), (self._a10, self._a11) = e[:2, :2].tolist()
        self._b0, self._b1 = e[:2, 2].tolist()
        self.period = 4.0 * self.amplitude / self.slope
        self.reset()

    def reset(self) -> None:
        self.x = self.v = 0.0

    def r(self, t: float) -> float:
        """The triangle 0 → +A → −A → 0 … at |dr/dt| = slope (figure 13)."""
        phase = (t / self.period + 0.25) % 1.0
        return self.sign * self.amplitude * (1.0 - 4.0 * abs(phase - 0.5))

    def sample(self, t: float) -> tuple[float, float, float]:
        """(x_m, ẋ_m, ẍ_m) at time t, then advance one sample."""
        w, z = self.params.omega, self.params.zeta
        x, v = self.x, self.v
        acc = w * w * (self.r(t) - x) - 2.0 * z * w * v       # eq (10)
        r_mid = self.r(t + 0.5 * self.dt)
        self.x = self._a00 * x + self._a01 * v + self._b0 * r_mid
        self.v = self._a10 * x + self._a11 * v + self._b1 * r_mid
        return x, v, acc
