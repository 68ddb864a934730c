"""Controllers: PI baseline, the adaptive controller and its networks (thesis ch. 3–4).

Named controllers are assembled in ``hdsim.catalog``.
"""

from hdsim.controllers.base import CONTROLLERS, Controller

__all__ = ["CONTROLLERS", "Controller"]
