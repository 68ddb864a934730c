"""The controller interface and the registry of controllers by name."""

from __future__ import annotations

from hdsim.registry import Registry

CONTROLLERS: Registry = Registry("controller")


class Controller:
    """One motor's controller: ``reset(rng)``, then ``u = ctrl(t, x, v, ref)`` each sample.

    x (rad) and v (rad/s) are the measured motor angle and velocity; ref is the reference
    model's (x_m, ẋ_m, ẍ_m). Returns DAC volts. After each call ``u_k``, ``u_a``, ``u_sl``
    (V) and ``m`` hold the parts of u (eq 24); ``network`` is the friction network or None.
    """

    network = None

    def __init__(self) -> None:
        self.u_k = self.u_a = self.u_sl = 0.0
        self.m = 1.0

    def reset(self, rng) -> None:
        self.u_k = self.u_a = self.u_sl = 0.0
        self.m = 1.0

    def __call__(self, t: float, x: float, v: float, ref: tuple[float, float, float]) -> float:
        raise NotImplementedError
