"""hdsim: a MuJoCo testbed for adaptive friction compensation of harmonic-drive motors.

Reproduces S. A. Tadayoni, "Adaptive Control of Harmonic Drive Motors with Parameter
Varying Friction using Structurally Dynamic Wavelet Networks". Equation numbers in
comments are the thesis's.
"""

from pathlib import Path

__version__ = "0.1.0"

REPO_ROOT = Path(__file__).resolve().parents[2]
MODEL_PATH = REPO_ROOT / "models" / "five_link.xml"
