"""Gymnasium environments of hdsim. ``hdsim/FiveBar-v0`` is registered on import of this
package, and on ``import hdsim`` when gymnasium was imported first:

    import gymnasium, hdsim
    env = gymnasium.make("hdsim/FiveBar-v0", config={"sim": {"duration": 5}})

(or ``gymnasium.make("hdsim.envs:hdsim/FiveBar-v0")`` with no import at all).
"""

from hdsim import ENV_ID, register_env
from hdsim.envs.five_bar import FiveBarEnv

register_env()

__all__ = ["ENV_ID", "FiveBarEnv"]
