"""``controller_step``: one sample of any controller, for the compiled simulation loop.

numba cannot call a function looked up at run time, so the dispatch over ``c.kind`` is
generated from ``base.KERNELS`` (``registry.KernelRegistry.dispatch``) once every module of
``hdsim.controllers`` is imported: a new controller registers its kernel with
``@KERNELS.add(name, args)`` in its own module and nothing here changes. The generated code
is the chain of ``if c.kind == …`` a hand-written dispatch would be, so the compiled loop
costs the same.
"""

from __future__ import annotations

import hdsim.controllers
from hdsim.controllers.base import KERNELS
from hdsim.registry import import_modules


def _generate():
    """The dispatch over every registered kernel. An unknown kind gives NaN, which the
    loop's divergence check stops on."""
    return KERNELS.dispatch(
        "controller_step", "math.nan",
        "DAC volts of controller c at time t (s) for measured x (rad), v (rad/s) and the "
        "reference (x_m, ẋ_m, ẍ_m); the parts of u are left in c.state.")


import_modules(hdsim.controllers, but="kernel")
controller_step, SOURCE = _generate()
