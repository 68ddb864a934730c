"""The plant: five-bar arm, harmonic drives, DC motors, encoder (thesis ch. 2, 6.1–6.2)."""

from hdsim.plant.encoder import Encoder, counts_of
from hdsim.plant.params import PlantParams
from hdsim.plant.plant import Plant, SimParams

__all__ = ["Encoder", "Plant", "PlantParams", "SimParams", "counts_of"]
