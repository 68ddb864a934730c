"""The controller's own plant model (eq 7), J_p ẍ + c_p ẋ + sgn(ẋ) f_p(x) = u, for tests of
the controllers against their equations: exact states, no encoder, no flexspline."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from hdsim.controllers.base import Controller
from hdsim.controllers.reference import ReferenceModel


def run_ideal(controller: Controller, reference: ReferenceModel, friction: Callable,
              J_p: float, c_p: float, duration: float, dt: float, substeps: int = 20,
              on_sample: Callable[[float, float, float], None] | None = None) -> np.ndarray:
    """Track ``reference`` on eq (7) with u held over each sample; returns e (rad) per sample.

    Integrated by semi-implicit Euler with ``substeps`` steps per sample; the friction is
    evaluated with the sign of the velocity (the sliding branch: the reference keeps moving).
    ``on_sample(t, x, v)`` is called after each controller call.
    """
    steps = int(round(duration / dt))
    h = dt / substeps
    x = v = 0.0
    errors = np.zeros(steps)
    for k in range(steps):
        t = k * dt
        ref = reference.sample(t)
        u = controller(t, x, v, ref)
        errors[k] = x - ref[0]
        if on_sample is not None:
            on_sample(t, x, v)
        for _ in range(substeps):
            sgn = np.sign(v) if v != 0 else np.sign(u)
            a = (u - c_p * v - sgn * float(friction(x))) / J_p
            v = float(v + h * a)
            x = float(x + h * v)
    return errors
