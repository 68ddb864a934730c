"""The friction network f̂_p(x) = Ĉ_0 + Σ α_i Ĉ_i Ψ_i(x) (eq 9), with its node bookkeeping.

The network input is the encoder angle, which takes ``table_points`` values per
revolution, so Ψ is tabulated once at those angles: evaluating the network is a column
lookup, exact for encoder-quantized input (nearest encoder angle otherwise).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hdsim.controllers.bases import NodeBasis

TWO_PI = 2.0 * math.pi
EVENT_FIELDS = ("t_s", "node", "change", "position_deg", "level", "reason")


class Network:
    """Weights and participation of every node of a basis; events of each change."""

    def __init__(self, basis: NodeBasis, table_points: int, f_max: float):
        self.basis = basis
        self.n = basis.n
        self.points = table_points
        grid = np.arange(table_points) * (TWO_PI / table_points)
        self.columns = np.ascontiguousarray(basis.evaluate(grid))  # (points, n): Ψ at each angle
        l1, l2 = basis.l1_l2()
        self.c0_bound = f_max                              # C̄_0: friction the amplifier can meet
        self.bound = f_max * l1 / np.maximum(l2, 1e-300)   # C̄_i ≥ |⟨f_p, Ψ_i⟩|/‖Ψ_i‖² (4.2)
        self.reset()

    def reset(self) -> None:
        self.c0 = 0.0
        self.weights = np.zeros(self.n)
        self.active = np.zeros(self.n, bool)      # α_i
        self.candidate = np.zeros(self.n, bool)   # entered the network: its weight adapts
        self.events: list[tuple] = []

    @property
    def n_active(self) -> int:
        return int(np.count_nonzero(self.active))

    def index(self, x: float) -> int:
        """Table column of motor angle x (rad)."""
        return int(round(x * (self.points / TWO_PI))) % self.points

    def value(self, psi: np.ndarray) -> float:
        """f̂_p where Ψ = psi = columns[index], eq (9)."""
        return self.c0 + _active_dot(self.weights, self.active, psi)

    def estimate(self, x: np.ndarray) -> np.ndarray:
        """f̂_p(x) (V) on an array of angles (rad), for figures."""
        psi = self.basis.evaluate(x)
        return self.c0 + psi[..., self.active] @ self.weights[self.active]

    def adapt(self, psi: np.ndarray, gradient: float, gain: float) -> None:
        """Ĉ_i += gain·℘(gradient·Ψ_i, Ĉ_i, C̄_i) for every entered node, then clip (eqs 30, 31)."""
        _adapt(self.weights, self.bound, self.candidate, psi, gradient, gain)

    def _log(self, t: float, i: int, change: int, reason: str) -> None:
        pos = float(self.basis.position_deg[i])
        self.events.append((t, i, change, pos, int(self.basis.level[i]), reason))

    def enter(self, i: int, t: float, reason: str) -> None:
        """Add node i with Ĉ_i = 0 (5.1)."""
        self.weights[i] = 0.0
        self.candidate[i] = True
        self.active[i] = True
        self._log(t, i, +1, reason)

    def retire(self, i: int, t: float, reason: str) -> None:
        """Return node i to the queue: it leaves and its weight stops adapting."""
        if self.active[i]:
            self._log(t, i, -1, reason)
        self.active[i] = False
        self.candidate[i] = False
        self.weights[i] = 0.0

    def set_active(self, i: int, on: bool, t: float, reason: str) -> None:
        """α_i ← on for an entered node, logging the change."""
        if self.active[i] != on:
            self.active[i] = on
            self._log(t, i, +1 if on else -1, reason)


@njit(cache=True)
def _active_dot(weights: np.ndarray, active: np.ndarray, psi: np.ndarray) -> float:
    total = 0.0
    for i in range(weights.shape[0]):
        if active[i]:
            total += weights[i] * psi[i]
    return total


@njit(cache=True)
def _adapt(weights, bound, candidate, psi, gradient, gain) -> None:
    for i in range(weights.shape[0]):
        if not candidate[i]:
            continue
        x = gradient * psi[i]
        w, z = weights[i], bound[i]
        if abs(w) < z or (w >= z and x < 0.0) or (w <= -z and x > 0.0):   # ℘, eq (31)
            w += gain * x
        weights[i] = min(max(w, -z), z)
