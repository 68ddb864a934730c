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
    """A thesis rule table: "if t is Large^t and row is R and column is C then out", plus
    "if t is Small^t then 0". Output sets are triangles of half-width 1 at −1, 0, +1 on a
    sampled universe [−2, 2]; every input may be an array (one inference per element)."""

    centres = np.array([-1.0, 0.0, 1.0])

    def __init__(self, table: list[list[int]], points: int = 201):
        self.table = np.asarray(table)
        self.universe = np.linspace(-2.0, 2.0, points)
        self.output_mf = np.stack([triangle(self.universe, c - 1.0, c, c + 1.0)
                                   for c in self.centres])            # (3, Y)
        self._cells = [self.table == k for k in (-1, 0, 1)]          # cells of each output

    def strengths(self, mu_t: np.ndarray, mu_row: np.ndarray, mu_col: np.ndarray) -> np.ndarray:
        """Per output set (…, 3): max over its rules of min over their antecedents."""
        cell = np.minimum(mu_row[..., :, None], mu_col[..., None, :])        # (…, 3, 3)
        cell = np.minimum(cell, mu_t[..., 1, None, None])                    # and Large^t
        per_out = np.stack([np.max(np.where(m, cell, 0.0), axis=(-2, -1)) for m in self._cells],
                           axis=-1)
        per_out[..., 1] = np.maximum(per_out[..., 1], mu_t[..., 0])          # Small^t → 0
        return per_out

    def infer(self, mu_t: np.ndarray, mu_row: np.ndarray, mu_col: np.ndarray) -> np.ndarray:
        """Crisp output: centre of gravity of the max of the clipped output sets."""
        w = self.strengths(mu_t, mu_row, mu_col)
        agg = np.minimum(w[..., :, None], self.output_mf).max(axis=-2)       # (…, Y)
        area = agg.sum(axis=-1)
        moment = agg @ self.universe
        return np.where(area > 0, moment / np.where(area > 0, area, 1.0), 0.0)


NEG, ZERO, POS = -1, 0, 1


# Table 1 (FA1): rows α Small/Medium/Large, columns β Negative/Zero/Positive → Δ_N
TABLE_1 = [[ZERO, ZERO, ZERO], [POS, POS, ZERO], [POS, POS, NEG]]
# Table 4 (FA2): rows ω Small/Medium/Large, columns ν Negative/Zero/Positive → Δα_i
TABLE_4 = [[ZERO, POS, POS], [NEG, ZERO, ZERO], [NEG, NEG, NEG]]
