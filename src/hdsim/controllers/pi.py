"""PI(D) baseline on motor position (6.5), gains from one rule on the nominal plant."""

from __future__ import annotations

from dataclasses import dataclass

from hdsim.controllers.base import Controller
from hdsim.params import positive


@dataclass(frozen=True)
class PIParams:
    bandwidth: float = positive(50.0)   # rad/s, triple closed-loop pole; = λ of eq (51)
    J_nominal: float = positive(2.45e-3)  # J_p, V·s²/rad, identified (eq 51)
    c_nominal: float = positive(75e-3)    # c_p, V·s/rad, identified (eq 51)
    u_limit: float = positive(10.0)     # V, DAC range the integrator must not wind past


def pid_gains(p: PIParams) -> tuple[float, float, float]:
    """K_p, K_i, K_d placing J s³ + (c + K_d) s² + K_p s + K_i at J (s + ω)³ (eq 7 nominal)."""
    w, J, c = p.bandwidth, p.J_nominal, p.c_nominal
    return 3.0 * J * w * w, J * w**3, max(3.0 * J * w - c, 0.0)


class PIDController(Controller):
    """u = −(K_p e + K_i ∫e + K_d ė), e = x − x_m; the integrator freezes while u saturates
    in the direction that would grow it (conditional-integration anti-windup)."""

    def __init__(self, params: PIParams, dt: float):
        super().__init__()
        self.params = params
        self.dt = dt
        self.kp, self.ki, self.kd = pid_gains(params)

    def reset(self, rng) -> None:
        super().reset(rng)
        self.integral = 0.0

    def __call__(self, t: float, x: float, v: float, ref: tuple[float, float, float]) -> float:
        x_m, v_m, _ = ref
        e, e_dot = x - x_m, v - v_m
        lim = self.params.u_limit
        trial = self.integral + e * self.dt
        u = -(self.kp * e + self.ki * trial + self.kd * e_dot)
        if abs(u) < lim or (u > 0) == (e > 0):        # saturated outward: keep the old integral
            self.integral = trial
        else:
            u = -(self.kp * e + self.ki * self.integral + self.kd * e_dot)
        self.u_k = u
        return max(-lim, min(lim, u))
