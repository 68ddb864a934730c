"""``controller_step``: one sample of any controller, for the compiled simulation loop."""

from __future__ import annotations

from numba import njit

from hdsim.controllers.adaptive import adaptive_step
from hdsim.controllers.base import ADAPTIVE, PID, ControllerArrays
from hdsim.controllers.openloop import openloop_step
from hdsim.controllers.pi import pid_step


@njit(cache=True)
def controller_step(c: ControllerArrays, t: float, x: float, v: float, x_m: float, v_m: float,
                    a_m: float) -> float:
    """DAC volts of controller c at time t (s) for measured x (rad), v (rad/s) and the
    reference (x_m, ẋ_m, ẍ_m); the parts of u are left in c.state."""
    if c.kind == ADAPTIVE:
        return adaptive_step(c, t, x, v, x_m, v_m, a_m)
    if c.kind == PID:
        return pid_step(c, x, v, x_m, v_m)
    return openloop_step(c, t)
