"""Faults injected into a run (`faults:` in YAML): sensor, actuator and plant failures.

One fault per run, on one motor, from ``start`` on (windows last ``duration``):
encoder-glitch (counts gained or missed at start, kept), encoder-dropout (reading frozen),
velocity-loss (velocity estimate 0), stuck-dac (DAC output held), resistance-step
(R → ratio·R), payload (mass added at the end effector).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hdsim.params import ConfigError, bounded, positive

FAULT_KINDS = ("none", "encoder-glitch", "encoder-dropout", "velocity-loss", "stuck-dac",
               "resistance-step", "payload")


@dataclass(frozen=True)
class FaultParams:
    kind: str = "none"                              # one of FAULT_KINDS
    motor: int = bounded(1, lo=1, hi=2)             # the motor it hits
    start: float = bounded(10.0, lo=0.0, hi=3600.0)  # s
    duration: float = bounded(0.5, lo=0.0, hi=3600.0)  # s, for dropout, velocity loss, stuck DAC
    glitch_counts: int = bounded(5, lo=-1000, hi=1000)  # counts gained (< 0: missed)
    resistance_ratio: float = positive(1.5)         # R after the step / R before
    payload_mass: float = bounded(0.5, lo=0.0, hi=100.0)  # kg added at the end effector

    def check(self, prefix: str = "faults") -> None:
        if self.kind not in FAULT_KINDS:
            raise ConfigError(f"config key '{prefix}.kind': unknown {self.kind!r}; "
                              f"choices: {', '.join(FAULT_KINDS)}")


class Faults:
    """Applies a FaultParams inside the control loop; ``reset()`` before each run."""

    def __init__(self, params: FaultParams):
        self.p = params
        self.j = params.motor - 1

    def reset(self) -> None:
        self.started = False
        self.held_count = self.held_vel = self.held_u = None

    def _window(self, t: float) -> bool:
        return self.p.start <= t < self.p.start + self.p.duration

    def sense(self, t: float, count: np.ndarray, vel: np.ndarray):
        """The encoder reading the controllers see."""
        kind, j = self.p.kind, self.j
        if kind == "encoder-glitch" and t >= self.p.start:
            count = count.copy()
            count[j] += self.p.glitch_counts
        elif kind == "encoder-dropout" and self._window(t):
            if self.held_count is None:
                self.held_count, self.held_vel = int(count[j]), float(vel[j])
            count, vel = count.copy(), vel.copy()
            count[j], vel[j] = self.held_count, self.held_vel
        elif kind == "velocity-loss" and self._window(t):
            vel = vel.copy()
            vel[j] = 0.0
        return count, vel

    def actuate(self, t: float, u: np.ndarray) -> np.ndarray:
        """The DAC command that reaches the plant."""
        if self.p.kind == "stuck-dac" and self._window(t):
            if self.held_u is None:
                self.held_u = float(u[self.j])
            u = u.copy()
            u[self.j] = self.held_u
        return u

    def change_plant(self, t: float, plant) -> None:
        """Once, at start: the resistance step or the payload."""
        if self.started or t < self.p.start:
            return
        self.started = True
        if self.p.kind == "resistance-step":
            plant.resistance_scale[self.j] = self.p.resistance_ratio
        elif self.p.kind == "payload":
            body = plant.model.body("end_effector").id
            plant.model.body_mass[body] += self.p.payload_mass
