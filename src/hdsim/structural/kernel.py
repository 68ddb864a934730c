"""``rule_step``: one sample of any structural rule, for the compiled adaptive controller.

Generated from ``rules.RULE_KERNELS`` once every module of ``hdsim.structural`` is imported,
the way ``controllers.kernel.controller_step`` is: a new rule registers its kernel with
``@RULE_KERNELS.add(name, args)`` in its own module and nothing here changes.
"""

from __future__ import annotations

import hdsim.structural
from hdsim.registry import import_modules
from hdsim.structural.rules import RULE_KERNELS

import_modules(hdsim.structural, but="kernel")
rule_step, SOURCE = RULE_KERNELS.dispatch(
    "rule_step", "None",
    "One sample of rule r on the network net, after its weights were updated; |e| = e_counts, "
    "|ẋ| = speed (rad/s). An unknown kind changes nothing.")
