"""Faults injected into a run (`faults:` in YAML): sensor, actuator and plant failures.

`faults:` is one fault (a mapping) or a list of them, combined; each on one motor, from
``start`` on (windows last ``duration``):
encoder-glitch (counts gained or missed at start, kept), encoder-dropout (reading frozen),
velocity-loss (velocity estimate 0), stuck-dac (DAC output held), resistance-step
(R → ratio·R), payload (mass added at the end effector).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from hdsim.jit import kernel
from hdsim.packed import Packed
from hdsim.params import ConfigError, bounded, positive, used_only
from hdsim.plant.plant import END_EFFECTOR

FAULT_KINDS = ("none", "encoder-glitch", "encoder-dropout", "velocity-loss", "stuck-dac",
               "resistance-step", "payload")
# the fields of FaultParams each kind reads (the others must stay at their defaults)
FAULT_FIELDS = {"none": (), "encoder-glitch": ("motor", "start", "glitch_counts"),
                **{k: ("motor", "start", "duration")
                   for k in ("encoder-dropout", "velocity-loss", "stuck-dac")},
                "resistance-step": ("motor", "start", "resistance_ratio"),
                "payload": ("start", "payload_mass")}
NONE, GLITCH, DROPOUT, VELOCITY_LOSS, STUCK_DAC, RESISTANCE_STEP, PAYLOAD = range(len(FAULT_KINDS))
PAR = Packed("FaultArrays.par, per fault")
KIND = PAR.add("KIND")                # NONE … PAYLOAD
MOTOR = PAR.add("MOTOR")              # 0 or 1
START = PAR.add("START")              # s
DURATION = PAR.add("DURATION")        # s
GLITCH_COUNTS = PAR.add("GLITCH_COUNTS")  # counts
RESISTANCE_RATIO = PAR.add("RESISTANCE_RATIO")  # 1
PAYLOAD_MASS = PAR.add("PAYLOAD_MASS")  # kg
STATE = Packed("FaultArrays.state, per fault")   # NaN: nothing held yet
STARTED = STATE.add("STARTED")        # 1 once the fault has acted on the plant
HELD_COUNT = STATE.add("HELD_COUNT")  # counts, the encoder count a dropout holds
HELD_VEL = STATE.add("HELD_VEL")      # rad/s, the velocity a dropout holds
HELD_U = STATE.add("HELD_U")          # V, the command a stuck DAC holds


@dataclass(frozen=True)
class FaultParams:
    kind: str = "none"                              # one of FAULT_KINDS
    motor: int = bounded(1, lo=1, hi=2)             # the motor it hits
    start: float = bounded(10.0, lo=0.0, hi=3600.0)  # s
    duration: float = bounded(0.5, lo=0.0, hi=3600.0)  # s, for dropout, velocity loss, stuck DAC
    glitch_counts: int = bounded(5, lo=-1000, hi=1000)  # counts gained (< 0: missed)
    resistance_ratio: float = positive(1.5, 100.0)  # R after the step / R before
    payload_mass: float = bounded(0.5, lo=0.0, hi=100.0)  # kg added at the end effector

    def check(self, prefix: str = "faults") -> None:
        if self.kind not in FAULT_KINDS:
            raise ConfigError(f"config key '{prefix}.kind': unknown {self.kind!r}; "
                              f"choices: {', '.join(FAULT_KINDS)}")
        used_only(self, "kind", FAULT_FIELDS, prefix)


MAX_FAULTS = 16     # faults of one run


class FaultArrays(NamedTuple):
    par: np.ndarray     # (faults, PAR.size)
    state: np.ndarray   # (faults, STATE.size)


class Faults:
    """Applies a list of FaultParams inside the control loop, in their order (a later
    fault acts on what the earlier ones left); ``reset()`` before each run."""

    def __init__(self, params: Sequence[FaultParams]):
        par = [PAR.pack(KIND=FAULT_KINDS.index(p.kind), MOTOR=p.motor - 1, START=p.start,
                        DURATION=p.duration, GLITCH_COUNTS=p.glitch_counts,
                        RESISTANCE_RATIO=p.resistance_ratio, PAYLOAD_MASS=p.payload_mass)
               for p in params]
        self.arrays = FaultArrays(np.array(par, float).reshape(len(par), PAR.size),
                                  np.zeros((len(par), STATE.size)))

    def reset(self) -> None:
        self.arrays.state[:] = STATE.pack(STARTED=0.0, HELD_COUNT=math.nan, HELD_VEL=math.nan,
                                          HELD_U=math.nan)

    def actuate(self, t: float, u: np.ndarray) -> np.ndarray:
        """The DAC command that reaches the plant."""
        u = np.array(u, float)
        faults_actuate(self.arrays, t, u)
        return u

    def change_plant(self, t: float, plant) -> None:
        """Once, at start: the resistance step or the payload."""
        faults_change_plant(self.arrays, t, plant.arrays)


@kernel
def _window(par, t: float) -> bool:
    return par[START] <= t < par[START] + par[DURATION]


@kernel
def faults_sense(f: FaultArrays, t: float, count, vel) -> None:
    """The encoder reading the controllers see, in place of count and vel."""
    for i in range(f.par.shape[0]):
        par, st = f.par[i], f.state[i]
        kind, j = par[KIND], int(par[MOTOR])
        if kind == GLITCH and t >= par[START]:
            count[j] += int(par[GLITCH_COUNTS])
        elif kind == DROPOUT and _window(par, t):
            if math.isnan(st[HELD_COUNT]):
                st[HELD_COUNT], st[HELD_VEL] = count[j], vel[j]
            count[j], vel[j] = int(st[HELD_COUNT]), st[HELD_VEL]
        elif kind == VELOCITY_LOSS and _window(par, t):
            vel[j] = 0.0


@kernel
def faults_actuate(f: FaultArrays, t: float, u) -> None:
    """The DAC command that reaches the plant, in place of u."""
    for i in range(f.par.shape[0]):
        par, st = f.par[i], f.state[i]
        if par[KIND] == STUCK_DAC and _window(par, t):
            j = int(par[MOTOR])
            if math.isnan(st[HELD_U]):
                st[HELD_U] = u[j]
            u[j] = st[HELD_U]


@kernel(inline=True)
def faults_change_plant(f: FaultArrays, t: float, plant) -> None:
    """Once per fault, at its start: the resistance step or the payload (plant: a PlantArrays)."""
    for i in range(f.par.shape[0]):
        par, st = f.par[i], f.state[i]
        if st[STARTED] or t < par[START]:
            continue
        st[STARTED] = 1.0
        if par[KIND] == RESISTANCE_STEP:
            plant.resistance_scale[int(par[MOTOR])] *= par[RESISTANCE_RATIO]
        elif par[KIND] == PAYLOAD:
            plant.body_mass[plant.ids[END_EFFECTOR]] += par[PAYLOAD_MASS]
