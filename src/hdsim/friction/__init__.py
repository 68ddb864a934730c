"""Motor-side friction: position-periodic profiles and the models that apply them."""

from hdsim.friction.models import FRICTION_MODELS, FrictionModel, FrictionParams, make_friction
from hdsim.friction.profiles import PROFILES, Profile, ProfileParams, make_profile

__all__ = [
    "FRICTION_MODELS", "FrictionModel", "FrictionParams", "make_friction",
    "PROFILES", "Profile", "ProfileParams", "make_profile",
]
