"""A vectorized Mamdani engine: singleton fuzzifier, AND = min, aggregation = max,
centre-of-gravity defuzzifier, then Round (6.3.2; the printed "T-norm and S-norms are Max
and Min" is the usual pair written in reverse). Every input may be an array: one
inference per element, all in array operations.
"""

from __future__ import annotations

import numpy as np


def falling(x: np.ndarray, a: float, b: float) -> np.ndarray:
    """1 for x ≤ a, 0 for x ≥ b, linear between."""
    if b <= a:
        return (np.asarray(x) <= a).astype(float)
    return np.minimum(np.maximum((b - np.asarray(x, float)) / (b - a), 0.0), 1.0)


def rising(x: np.ndarray, a: float, b: float) -> np.ndarray:
    """0 for x ≤ a, 1 for x ≥ b, linear between."""
    return 1.0 - falling(x, a, b)


def triangle(x: np.ndarray, a: float, b: float, c: float) -> np.ndarray:
    """0 outside (a, c), 1 at b."""
    x = np.asarray(x, float)
    left = (x - a) / (b - a) if b > a else (x >= b).astype(float)
    right = (c - x) / (c - b) if c > b else (x <= b).astype(float)
    return np.maximum(np.minimum(left, right), 0.0)


def small_medium_large(x, abc: tuple[float, float, float]) -> np.ndarray:
    """Small falls 1→0 over [A, B], Medium is the triangle (A, B, C), Large rises over [B, C]."""
    a, b, c = abc
    return np.stack([falling(x, a, b), triangle(x, a, b, c), rising(x, b, c)], axis=-1)


def negative_zero_positive(x, ab: tuple[float, float]) -> np.ndarray:
    """Negative falls 1→0 over [−A, 0], Zero is the triangle (−B, 0, B), Positive rises over [0, A]."""
    a, b = ab
    return np.stack([falling(x, -a, 0.0), triangle(x, -b, 0.0, b), rising(x, 0.0, a)], axis=-1)


def small_large(x, ab: tuple[float, float]) -> np.ndarray:
    """Small^t falls 1→0 over [A, B]; Large^t is its complement."""
    small = falling(x, ab[0], ab[1])
    return np.stack([small, 1.0 - small], axis=-1)


def round_half_away(x: np.ndarray) -> np.ndarray:
    """Round(x): the closest integer, halves away from zero."""
    return np.sign(x) * np.floor(np.abs(x) + 0.5)


class Mamdani:
    """Rules ``(antecedent set index per input or None, output index)``; output sets are
    triangles of half-width 1 centred at ``centres`` on a sampled universe."""

    def __init__(self, rules: list[tuple[tuple[int | None, ...], int]],
                 centres=(-1.0, 0.0, 1.0), points: int = 201):
        self.rules = rules
        self.centres = np.asarray(centres, float)
        lo, hi = self.centres.min() - 1.0, self.centres.max() + 1.0
        self.universe = np.linspace(lo, hi, points)
        self.output_mf = np.stack([triangle(self.universe, c - 1.0, c, c + 1.0)
                                   for c in self.centres])          # (K, Y)
        self.n_inputs = len(rules[0][0])
        # a "don't care" antecedent reads a padded membership column of ones
        self._sets = np.array([[-1 if s is None else s for s in sets] for sets, _ in rules])
        self._vars = np.arange(self.n_inputs)
        out = np.array([r[1] for r in rules])
        self._rule_to_out = (out[:, None] == np.arange(len(self.centres))).astype(float)

    def _stack(self, memberships: list[np.ndarray]) -> np.ndarray:
        width = max(m.shape[-1] for m in memberships) + 1
        shape = np.broadcast_shapes(*(m.shape[:-1] for m in memberships))
        stacked = np.ones(shape + (self.n_inputs, width))
        for v, m in enumerate(memberships):
            stacked[..., v, : m.shape[-1]] = m
        return stacked

    def firing(self, memberships: list[np.ndarray]) -> np.ndarray:
        """Rule strengths (..., R): min over each rule's antecedents (AND = min)."""
        stacked = self._stack(memberships)                      # (..., V, S+1)
        return stacked[..., self._vars, self._sets].min(axis=-1)  # (..., R)

    def infer(self, memberships: list[np.ndarray]) -> np.ndarray:
        """Crisp output (COG) for fuzzified inputs; 0 where no rule fires."""
        w = self.firing(memberships)                                          # (..., R)
        per_out = (w[..., :, None] * self._rule_to_out).max(axis=-2)          # (..., K) max
        agg = np.minimum(per_out[..., :, None], self.output_mf).max(axis=-2)  # (..., Y)
        area = agg.sum(axis=-1)
        moment = agg @ self.universe
        return np.where(area > 0, moment / np.where(area > 0, area, 1.0), 0.0)


NEG, ZERO, POS = -1, 0, 1
OUT = {NEG: 0, ZERO: 1, POS: 2}


def table_rules(table: list[list[int]]) -> list[tuple[tuple[int | None, ...], int]]:
    """Rules of a thesis table: inputs (t, row variable, column variable); the table's
    cells apply when t is Large, and "t is Small → 0" is one rule more."""
    rules = [((1, r, c), OUT[out]) for r, row in enumerate(table) for c, out in enumerate(row)]
    rules.append(((0, None, None), OUT[ZERO]))
    return rules


# Table 1 (FA1): rows α Small/Medium/Large, columns β Negative/Zero/Positive → Δ_N
TABLE_1 = [[ZERO, ZERO, ZERO], [POS, POS, ZERO], [POS, POS, NEG]]
# Table 4 (FA2): rows ω Small/Medium/Large, columns ν Negative/Zero/Positive → Δα_i
TABLE_4 = [[ZERO, POS, POS], [NEG, ZERO, ZERO], [NEG, NEG, NEG]]
