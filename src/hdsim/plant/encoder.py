"""Incremental encoder on the motor shaft and its velocity estimators (6.1, 6.2.1)."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from hdsim.jit import kernel


def counts_of(q: np.ndarray, counts_per_rev: int) -> np.ndarray:
    """Whole encoder counts of the motor angle q (rad): floor(q·counts/2π)."""
    return np.floor(np.asarray(q) * (counts_per_rev / (2.0 * math.pi))).astype(np.int64)


class EncoderArrays(NamedTuple):
    """The encoder's constants and state, as the compiled loop reads and writes them."""

    par: np.ndarray       # pitch (rad), dt (s), switch (counts/sample), timeout (s), counts/rad
    count: np.ndarray     # int64 (n,): counts at the last reading
    q_prev: np.ndarray    # (n,) rad: shaft angle at the last reading
    t_prev: np.ndarray    # (1,) s: time of the last reading
    edge_t: np.ndarray    # (n,) s: time of the last edge
    edge_dt: np.ndarray   # (n,) s: time between the last two edges
    edge_dir: np.ndarray  # (n,) direction of the last edge (±1, 0 before any)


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
        par = [2.0 * math.pi / counts_per_rev, dt, switch_counts, timeout,
               counts_per_rev / (2.0 * math.pi)]
        self.arrays = EncoderArrays(np.array(par, float), np.zeros(n, np.int64), np.zeros(n),
                                    np.zeros(1), np.zeros(n), np.zeros(n), np.zeros(n))
        self.counts_per_rev = counts_per_rev
        self.n = n

    def reset(self, q0: np.ndarray, t0: float = 0.0) -> None:
        a = self.arrays
        a.count[:] = counts_of(q0, self.counts_per_rev)
        a.q_prev[:] = q0
        a.t_prev[0] = t0
        a.edge_t[:] = -np.inf
        a.edge_dt[:] = np.inf
        a.edge_dir[:] = 0.0

    def read(self, q: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Counts and velocity estimate (rad/s) at time t for true shaft angles q (rad)."""
        count, vel = np.empty(self.n, np.int64), np.empty(self.n)
        encoder_read(self.arrays, np.asarray(q, float), t, count, vel)
        return count, vel


@kernel
def encoder_read(enc: EncoderArrays, q, t, count_out, vel_out) -> None:
    """Counts and velocity (rad/s) of shaft angles q (rad) at time t into the outputs."""
    pitch, dt, switch, timeout, per_rad = enc.par[0], enc.par[1], enc.par[2], enc.par[3], enc.par[4]
    for j in range(q.shape[0]):
        count = np.int64(math.floor(q[j] * per_rad))
        moved = count - enc.count[j]
        if moved != 0:
            _edges(enc, j, moved, enc.q_prev[j], q[j], t)
        since = t - enc.edge_t[j]
        if abs(moved) >= switch:
            vel_out[j] = moved * pitch / dt                              # finite difference
        elif since > timeout or not math.isfinite(enc.edge_dt[j]):
            vel_out[j] = 0.0
        else:
            interval = max(enc.edge_dt[j], since)                     # a slowing shaft bounds it
            vel_out[j] = enc.edge_dir[j] * pitch / interval           # inverse time
        count_out[j] = count
    for j in range(q.shape[0]):
        enc.count[j] = count_out[j]
        enc.q_prev[j] = q[j]
    enc.t_prev[0] = t


@kernel
def _edges(enc: EncoderArrays, j, moved, q0, q1, t) -> None:
    pitch, t_prev = enc.par[0], enc.t_prev[0]
    direction = 1.0 if moved > 0 else -1.0
    last_edge_count = enc.count[j] + moved + (0 if moved > 0 else 1)
    q_edge = last_edge_count * pitch
    frac = (q_edge - q0) / (q1 - q0) if q1 != q0 else 1.0
    t_last = t_prev + min(max(frac, 0.0), 1.0) * (t - t_prev)
    if abs(moved) >= 2:
        interval = pitch / abs(q1 - q0) * (t - t_prev)
    elif direction == enc.edge_dir[j]:
        interval = t_last - enc.edge_t[j]
    else:
        interval = math.inf                                      # reversal: no speed yet
    enc.edge_dt[j] = max(interval, 1e-9)
    enc.edge_t[j] = t_last
    enc.edge_dir[j] = direction
