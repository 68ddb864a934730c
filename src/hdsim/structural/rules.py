"""Structural-adaptation rules: which nodes of the network take part (α_i), ch. 5.

A rule's ``reset(network, rng)`` sets the first structure; ``step(t, e_counts, network)``
runs once per sample after the weights are updated and changes α between samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hdsim.controllers.network import Network
from hdsim.params import bounded, positive
from hdsim.registry import Registry
from hdsim.structural.fuzzy import (
    TABLE_1,
    TABLE_4,
    Mamdani,
    fa2_flips,
    round_half_away,
)

STRUCTURAL: Registry = Registry("structural rule")


@dataclass(frozen=True)
class FuzzyParams:
    alpha: tuple[float, float, float] = (2.0, 7.0, 12.0)  # counts, A B C of α = |e| (eq 51)
    beta: tuple[float, float] = (5.0, 5.0)                 # counts, A B of β (eq 51)
    omega: tuple[float, float, float] = (0.01, 0.05, 0.10)  # V, A B C of ω_i (eq 51, see MODEL.md)
    nu: tuple[float, float] = (0.05, 0.05)                 # V, A B of ν_i (eq 51, see MODEL.md)
    t_small: tuple[float, float] = (0.1, 0.2)              # s, Small^t falls over [A, B] (eq 51)
    p: float = positive(1.0)                               # s, δ* time constant (eqs 48, 51)
    d: float = positive(3.0)                               # exponent of κ (eqs 48, 51)
    weight_threshold: float = bounded(0.01, lo=0.0)        # C^m, V (eq 50; not given: chosen)
    weight_filter_tau: float = positive(0.5)               # τ, s, of C_i* (eq 50; not given)
    fa2: bool = True                                       # run FA2 beside FA1


@dataclass(frozen=True)
class SannerParams:
    threshold: float = bounded(0.01, lo=0.0)   # V, |Ĉ_i| kept above this (1.4, 5)


@dataclass(frozen=True)
class StaticParams:
    nodes: int = bounded(31, lo=0)   # the first nodes of the queue, all active (levels 0–4)


class StructuralRule:
    def reset(self, network: Network, rng: np.random.Generator) -> None:
        raise NotImplementedError

    def step(self, t: float, e_counts: float, network: Network) -> None:
        raise NotImplementedError


@STRUCTURAL.add("static")
class StaticRule(StructuralRule):
    """A fixed network: the first ``nodes`` nodes of the queue, active from the start."""

    def __init__(self, params: StaticParams, dt: float):
        self.params = params

    def reset(self, network: Network, rng) -> None:
        for i in range(min(self.params.nodes, network.n)):
            network.enter(i, 0.0, "static")

    def step(self, t: float, e_counts: float, network: Network) -> None:
        pass


@STRUCTURAL.add("fuzzy")
class FuzzyRule(StructuralRule):
    """FA1 (eq 48, table 1) adds the next queued node or removes the last added; FA2
    (eq 50, table 4) removes a node whose weight stays small or chatters and brings back
    one that matters again. A removed node's weight keeps adapting so that it can."""

    def __init__(self, params: FuzzyParams, dt: float):
        self.params = params
        self.dt = dt
        self.fa1 = Mamdani(TABLE_1)
        self.fa2 = Mamdani(TABLE_4)
        self._fa1_sets = tuple(np.asarray(v, float) for v in (params.t_small, params.alpha,
                                                               params.beta))
        self._fa2_sets = tuple(np.asarray(v, float) for v in (params.t_small, params.omega,
                                                               params.nu))
        self._filter_gain = 1.0 - math.exp(-dt / params.weight_filter_tau)  # C_i*, per sample

    def reset(self, network: Network, rng) -> None:
        n = network.n
        self.next_node = 0                   # head of the queue
        self.added: list[int] = []           # nodes FA1 added, last on top
        self.t_alpha = 0.0                   # t_α: last change of the node count
        self.err_integral = 0.0              # ∫_{t_α}^t |e| dt
        self.delta_star = None               # δ*
        self.t_node = np.zeros(n)            # t_i^α
        self.c_star = np.zeros(n)            # C_i*
        self.omega_integral = np.zeros(n)    # ∫_{t_i^α}^t |C_i − C_i*| dt
        self._flips = np.zeros(n, np.int64)
        self._fa2_args = (*self._fa2_sets, self.fa2.table, self.fa2.universe,
                          self.fa2.output_mf, self._flips)

    # -- FA1 ------------------------------------------------------------------------------
    def fa1_inputs(self, t: float, e_counts: float) -> tuple[float, float, float]:
        """α, β (counts) and t − t_α (s) after this sample, eq (48)."""
        p, dt = self.params, self.dt
        self.err_integral += e_counts * dt
        elapsed = t - self.t_alpha
        delta = self.err_integral / elapsed if elapsed > 0 else e_counts
        if self.delta_star is None:
            self.delta_star = delta
        ratio = min(delta / self.delta_star, 1.0) if self.delta_star > 0 else 1.0
        tau = (ratio**p.d) * p.p                                  # κ p
        gain = 1.0 - math.exp(-dt / tau) if tau > 0 else 1.0
        self.delta_star += gain * (delta - self.delta_star)       # δ* = δ/(κ p s + 1)
        return e_counts, delta - self.delta_star, elapsed

    def fa1_output(self, alpha: float, beta: float, elapsed: float) -> float:
        return self.fa1.crisp(elapsed, alpha, beta, *self._fa1_sets)

    def step(self, t: float, e_counts: float, network: Network) -> None:
        p, dt = self.params, self.dt
        alpha, beta, elapsed = self.fa1_inputs(t, e_counts)
        # while Small^t is 1 only the rule "→ 0" fires: the output is 0 without inference
        dwell = elapsed > p.t_small[0]
        change = int(round_half_away(self.fa1_output(alpha, beta, elapsed))) if dwell else 0
        if change > 0 and self.next_node < network.n:
            i = self.next_node
            network.enter(i, t, "FA1 add")
            self.next_node += 1
            self.added.append(i)
            self._node_changed(i, t)
            self.c_star[i] = 0.0                     # a new node starts at Ĉ_i = 0 (5.1)
            self._count_changed(t)
        elif change < 0 and self.added:
            i = self.added.pop()
            network.retire(i, t, "FA1 remove last added")
            self.next_node = i
            self._count_changed(t)

        if not p.fa2:
            return
        count = fa2_flips(t, dt, network.weights, network.candidate, network.active, self.c_star,
                          self.omega_integral, self.t_node, self._filter_gain, p.weight_threshold,
                          *self._fa2_args)
        for i in self._flips[:count]:
            on = not network.active[i]
            network.set_active(int(i), on, t, "FA2 bring back" if on else "FA2 remove")
            self._node_changed(int(i), t)
            self._count_changed(t)

    def _node_changed(self, i: int, t: float) -> None:
        """t_i^α ← t: ω_i restarts its average (eq 50); the filter C_i* runs on."""
        self.t_node[i] = t
        self.omega_integral[i] = 0.0

    def _count_changed(self, t: float) -> None:
        self.t_alpha = t
        self.err_integral = 0.0


@STRUCTURAL.add("sanner")
class SannerRule(StructuralRule):
    """Sanner & Slotine's rule as the thesis gives it (1.4, 5): every node of the grid
    adapts; it takes part while |Ĉ_i| is above the threshold or growing, and leaves when
    below and shrinking. Evaluated every sample, no dwell time."""

    def __init__(self, params: SannerParams, dt: float):
        self.params = params

    def reset(self, network: Network, rng) -> None:
        network.candidate[:] = True
        self.previous = np.abs(network.weights)

    def step(self, t: float, e_counts: float, network: Network) -> None:
        mag = np.abs(network.weights)
        keep = (mag >= self.params.threshold) | (mag > self.previous)
        self.previous = mag
        for i in np.nonzero(keep != network.active)[0]:
            network.set_active(i, bool(keep[i]), t,
                               "Sanner keep" if keep[i] else "Sanner drop")
