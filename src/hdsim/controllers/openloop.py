"""Open-loop voltage waveforms for identification: steps, sines, chirps (from YAML)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from hdsim.controllers.base import Controller
from hdsim.params import ConfigError, bounded, positive

WAVEFORMS = ("steps", "sine", "chirp")


@dataclass(frozen=True)
class OpenLoopParams:
    waveform: str = "chirp"                  # one of steps, sine, chirp
    amplitude: float = bounded(2.0, lo=0.0)  # V (sine, chirp)
    offset: float = 0.0                      # V, added to every waveform
    frequency: float = positive(1.0)         # Hz (sine); start frequency (chirp)
    frequency_end: float = positive(10.0)    # Hz, end of the chirp
    sweep_time: float = positive(10.0)       # s, chirp duration, then it repeats
    levels: tuple[float, ...] = (1.0, -1.0)  # V (steps), each held for hold_time
    hold_time: float = positive(1.0)         # s (steps)
    gains: tuple[float, float] = (1.0, -1.0)  # per motor: × waveform (−1 mirrors, as the reference)

    def check(self, prefix: str = "openloop") -> None:
        if self.waveform not in WAVEFORMS:
            raise ConfigError(f"config key '{prefix}.waveform': unknown {self.waveform!r}; "
                              f"choices: {', '.join(WAVEFORMS)}")
        if not self.levels:
            raise ConfigError(f"config key '{prefix}.levels': need at least one level")


def waveform(p: OpenLoopParams, t: float) -> float:
    """The open-loop DAC voltage at time t (s)."""
    if p.waveform == "steps":
        return p.offset + p.levels[int(t // p.hold_time) % len(p.levels)]
    if p.waveform == "sine":
        return p.offset + p.amplitude * math.sin(2.0 * math.pi * p.frequency * t)
    tau = math.fmod(t, p.sweep_time)                 # linear chirp f0 → f1
    k = (p.frequency_end - p.frequency) / p.sweep_time
    return p.offset + p.amplitude * math.sin(2.0 * math.pi * (p.frequency * tau + 0.5 * k * tau**2))


class OpenLoop(Controller):
    def __init__(self, params: OpenLoopParams, motor: int):
        super().__init__()
        self.params = params
        self.gain = params.gains[motor - 1]

    def __call__(self, t, x, v, ref) -> float:
        self.u_k = self.gain * waveform(self.params, t)
        return self.u_k
