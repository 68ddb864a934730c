"""Model-reference adaptive controller with a friction network (eqs 24–31, ch. 4)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hdsim.controllers.base import Controller
from hdsim.controllers.network import Network
from hdsim.params import bounded, positive


@dataclass(frozen=True)
class AdaptiveParams:
    lam: float = positive(50.0)         # λ, 1/s (eq 51)
    k: float = positive(0.03)           # k, V·s/rad (eq 51)
    gamma_0: float = bounded(1.0, lo=0.0, hi=1e9)   # γ_0, adaptation gain of the bias Ĉ_0 (eq 51)
    gamma_i: float = bounded(10.0, lo=0.0, hi=1e9)  # γ_i, adaptation gain of node weights (eq 51)
    J_hat: float = positive(2.45e-3)    # Ĵ_p, V·s²/rad, identified offline (eq 51, 6.3.1-4)
    c_hat: float = positive(75e-3)      # ĉ_p, V·s/rad, identified offline (eq 51)
    adapt_J_c: bool = False             # adapt Ĵ_p and ĉ_p too (eq 30) instead of fixing them
    gamma_J: float = bounded(1e-4, lo=0.0, hi=1e9)  # γ_J when adapt_J_c
    gamma_c: float = bounded(1e-3, lo=0.0, hi=1e9)  # γ_c when adapt_J_c
    J_c_bound_ratio: float = bounded(4.0, lo=1.0, hi=1e9)  # J̄_p = ratio·Ĵ_p(0), c̄_p likewise
    k_sl: float = positive(3.0)         # k_sl, V, sliding gain outside A_d (eq 26)
    working_range_counts: float = positive(150.0)  # A_d: |e| ≤ this many counts (eq 27)
    u_limit: float = positive(10.0)     # V, the DAC range: commands beyond it are clipped


def projection(x: float, y: float, z: float) -> float:
    """℘(x, y, z) of eq (31): x unless y is at its bound ±z and x pushes it outward.
    (The node weights use the same rule inside the compiled ``Network.adapt``.)"""
    return x if abs(y) < z or (y >= z and x < 0) or (y <= -z and x > 0) else 0.0


class AdaptiveController(Controller):
    """u = m(u_k + u_a) + (1−m)u_sl (eq 24) with f̂_p from a network (eq 9).

    Signs follow from V (eq 40): with J_p ṡ + k s = J̃ ẍ_r + c̃ ẋ + (f̂_p − f_p) sgn(ẋ)
    (eq 35), the laws Ĉ̇_i = −γ_i Ψ_i sgn(ẋ) s etc. make V̇ = −k s² + (terms of f_err).
    """

    def __init__(self, params: AdaptiveParams, network: Network, structural, dt: float,
                 counts_per_rad: float):
        super().__init__()
        self.params = params
        self.network = network
        self.structural = structural
        self.dt = dt
        self.counts_per_rad = counts_per_rad
        self.e_ad = params.working_range_counts / counts_per_rad   # rad

    def reset(self, rng) -> None:
        super().reset(rng)
        p = self.params
        self.J_hat, self.c_hat = p.J_hat, p.c_hat
        self.J_bar, self.c_bar = p.J_c_bound_ratio * p.J_hat, p.J_c_bound_ratio * p.c_hat
        self.network.reset()
        self.structural.reset(self.network, rng)
        self.s = 0.0

    def lyapunov(self, J_p: float, c_p: float, c0: float, weights: np.ndarray) -> float:
        """V of eq (40) for the true J_p, c_p and the network's true weights."""
        p, net = self.params, self.network
        v = 0.5 * J_p * self.s**2
        if p.gamma_0 > 0:
            v += 0.5 / p.gamma_0 * (net.c0 - c0) ** 2
        if p.gamma_i > 0:
            v += 0.5 / p.gamma_i * float(np.sum((net.weights - weights)[net.candidate] ** 2))
        if p.adapt_J_c:
            v += 0.5 / p.gamma_J * (self.J_hat - J_p) ** 2 + 0.5 / p.gamma_c * (self.c_hat - c_p) ** 2
        return v

    def __call__(self, t: float, x: float, v: float, ref: tuple[float, float, float]) -> float:
        p, net, dt = self.params, self.network, self.dt
        x_m, v_m, a_m = ref
        e = x - x_m                                   # eq (29)
        e_dot = v - v_m
        s = e_dot + p.lam * e                         # eq (29)
        x_r = a_m - p.lam * e_dot                     # eq (29): ẍ_r
        sgn = (v > 0) - (v < 0)
        psi = net.columns[net.index(x)]
        self.s = s
        self.m = 1.0 if abs(e) <= self.e_ad else 0.0  # eq (27)
        # the weights are updated with this sample's s before they are used, so the
        # estimate that goes out is one sample fresher (Euler step of eq 30)
        if self.m and sgn:                            # adapt inside A_d only
            g = -sgn * s                              # eq (30): −sgn(ẋ)·s
            bar = net.c0_bound
            c0 = net.c0 + dt * p.gamma_0 * projection(g, net.c0, bar)   # eqs (30), (31)
            net.c0 = min(max(c0, -bar), bar)
            net.adapt(psi, g, dt * p.gamma_i)         # eqs (30), (31), entered nodes only
        if self.m and p.adapt_J_c:
            self.J_hat += dt * p.gamma_J * projection(-x_r * s, self.J_hat, self.J_bar)
            self.c_hat += dt * p.gamma_c * projection(-v * s, self.c_hat, self.c_bar)
        f_hat = net.value(psi)                        # eq (9)
        self.u_k = -p.k * s                           # eq (25)
        self.u_a = self.J_hat * x_r + self.c_hat * v + sgn * f_hat   # eq (28), F̂_p = −sgn f̂_p
        self.u_sl = -p.k_sl * ((s > 0) - (s < 0))     # eq (26)
        u = self.m * (self.u_k + self.u_a) + (1.0 - self.m) * self.u_sl  # eq (24)
        self.structural.step(t, abs(e) * self.counts_per_rad, net)
        return min(max(u, -p.u_limit), p.u_limit)
