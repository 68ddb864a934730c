"""Incremental encoder on the motor shaft and its velocity estimators (6.1, 6.2.1)."""

from __future__ import annotations

import math

import numpy as np


def counts_of(q: np.ndarray, counts_per_rev: int) -> np.ndarray:
    """Whole encoder counts of the motor angle q (rad): floor(q·counts/2π)."""
    return np.floor(np.asarray(q) * (counts_per_rev / (2.0 * math.pi))).astype(np.int64)


class Encoder:
    """1440-count encoder with inverse-time and finite-difference velocity, switched by speed.

    Inverse time (the thesis's external microcontroller): the count pitch over the time
    between the last two edges. The edge times come from interpolating the shaft angle
    between samples, as the microcontroller's fast timer would see them. Finite
    difference: counts moved in one sample times the pitch over the sample time, used
    when at least ``switch_counts`` counts pass per sample. No edge for ``timeout`` s → 0.
    """

    def __init__(self, counts_per_rev: int, dt: float, switch_counts: int, timeout: float,
                 n: int = 2):
        self.cpr = counts_per_rev
        self.pitch = 2.0 * math.pi / counts_per_rev
        self.dt = dt
        self.switch_counts = switch_counts
        self.timeout = timeout
        self.n = n

    def reset(self, q0: np.ndarray, t0: float = 0.0) -> None:
        self.count = counts_of(q0, self.cpr)
        self.q_prev = np.array(q0, float)
        self.t_prev = t0
        self.edge_t = np.full(self.n, -np.inf)       # time of the last edge
        self.edge_dt = np.full(self.n, np.inf)       # time between the last two edges
        self.edge_dir = np.zeros(self.n)             # direction of the last edge

    def read(self, q: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Counts and velocity estimate (rad/s) at time t for true shaft angles q (rad)."""
        count = counts_of(q, self.cpr)
        vel = np.empty(self.n)
        for j in range(self.n):
            moved = int(count[j] - self.count[j])
            if moved:
                self._edges(j, moved, float(self.q_prev[j]), float(q[j]), t)
            since = t - self.edge_t[j]
            if abs(moved) >= self.switch_counts:
                vel[j] = moved * self.pitch / self.dt                 # finite difference
            elif since > self.timeout or not math.isfinite(self.edge_dt[j]):
                vel[j] = 0.0
            else:
                interval = max(self.edge_dt[j], since)             # a slowing shaft bounds it
                vel[j] = self.edge_dir[j] * self.pitch / interval  # inverse time
        self.count, self.q_prev, self.t_prev = count, np.array(q, float), t
        return count, vel

    def _edges(self, j: int, moved: int, q0: float, q1: float, t: float) -> None:
        direction = 1.0 if moved > 0 else -1.0
        last_edge_count = self.count[j] + moved + (0 if moved > 0 else 1)
        q_edge = last_edge_count * self.pitch
        frac = (q_edge - q0) / (q1 - q0) if q1 != q0 else 1.0
        t_last = self.t_prev + min(max(frac, 0.0), 1.0) * (t - self.t_prev)
        if abs(moved) >= 2:
            interval = self.pitch / abs(q1 - q0) * (t - self.t_prev)
        elif direction == self.edge_dir[j]:
            interval = t_last - self.edge_t[j]
        else:
            interval = math.inf                                 # reversal: no speed yet
        self.edge_dt[j] = max(interval, 1e-9)
        self.edge_t[j] = t_last
        self.edge_dir[j] = direction
