"""The calibration's space file: the open constants and their ranges, the study's
fidelities, the objective's weights and the held-out validation (issue 13)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from hdsim import code_fingerprint
from hdsim.cli import UsageError, experiment_section
from hdsim.config import Config, merged, names_its_file, read_yaml
from hdsim.friction.profiles import has_members
from hdsim.params import ConfigError, bounded, overlay, to_dict
from hdsim.study.objective import ObjectiveWeights
from hdsim.study.sweep import nested

MAX_GRID = 1000                                      # intervals of a range with a step

@dataclass(frozen=True)
class StudyParams:
    seeds: int = bounded(4, lo=1, hi=100)                # fit seeds 0..K−1 at full fidelity
    # friction family members fitted on, each with the seeds (empty: the config's one profile)
    members: tuple[int, ...] = bounded((), lo=0, hi=2**32 - 1)
    duration: float = bounded(120.0, lo=0.0, hi=3600.0, lo_open=True)  # s, full run length
    # (s, seeds) of the rungs before the full one (seeds of every fit member); checked in check()
    low_fidelity: tuple[tuple[float, int], ...] = ((20.0, 1), (60.0, 1))
    reduction_factor: int = bounded(3, lo=2, hi=10)      # the pruner keeps the best 1/this of a rung
    startup_trials: int = bounded(10, lo=0, hi=10000)    # TPE: random trials before it models
    sampler_seed: int = bounded(0, lo=0, hi=2**32 - 1)

    def check(self, prefix: str = "study") -> None:
        for i, (duration, seeds) in enumerate(self.low_fidelity):
            if not 0 < duration <= 3600 or seeds < 1:
                raise ConfigError(f"config key '{prefix}.low_fidelity[{i}]': expected "
                                  f"[seconds in (0, 3600], seeds >= 1], got [{duration}, {seeds}]")


@dataclass(frozen=True)
class ValidationParams:
    seeds: tuple[int, ...] = bounded((4, 5, 6, 7), lo=0, hi=2**32 - 1)  # held-out run seeds, fit's profile(s)
    members: tuple[int, ...] = bounded((), lo=0, hi=2**32 - 1)           # held-out family members
    member_seeds: tuple[int, ...] = bounded((0, 1), lo=0, hi=2**32 - 1)  # run seeds of each held-out member
    profiles: tuple[int, ...] = bounded((1, 2, 3), lo=0, hi=2**32 - 1)  # seeds of "random" friction profiles
    profile_seeds: tuple[int, ...] = bounded((4,), lo=0, hi=2**32 - 1)  # run seeds of each random profile


@dataclass(frozen=True)
class Constant:
    key: str        # dotted config key, e.g. fuzzy.weight_filter_tau
    low: float
    high: float
    log: bool       # sampled uniformly in log(value)
    prior: float    # the a-priori value: the base configuration's
    step: float | None = None   # a linear range on a grid low, low + step, …, high


@dataclass(frozen=True)
class Space:
    constants: tuple[Constant, ...]
    base: Config                      # defaults + the file's config sections
    overrides: dict                   # the file's config sections as written
    study: StudyParams = field(default_factory=StudyParams)
    weights: ObjectiveWeights = field(default_factory=ObjectiveWeights)
    validation: ValidationParams = field(default_factory=ValidationParams)

    def config(self, params: dict[str, float]) -> Config:
        """The base configuration with the constants ``params`` (dotted key → value)."""
        config = self.base
        for key, value in params.items():
            config = overlay(config, nested(key, value))
        return config

    @property
    def rungs(self) -> list[tuple[float, int]]:
        """(duration s, seeds) of each fidelity, lowest first, the full one last; rungs longer
        than the full length are cut to it and repeated rungs dropped."""
        full = (self.study.duration, self.study.seeds)
        out: list[tuple[float, int]] = []
        for duration, seeds in (*self.study.low_fidelity, full):
            rung = (min(duration, full[0]), min(seeds, full[1]))
            if not out or rung != out[-1]:
                out.append(rung)
        if out[-1] != full:
            out.append(full)
        return out

    def fit_runs(self, seeds: int) -> list[tuple[int | None, int]]:
        """(member, seed) of a rung's runs: seeds 0..seeds−1 of every fit member (member None:
        the base's one profile), seed by seed."""
        return [(m, s) for s in range(seeds) for m in (self.study.members or (None,))]

    def fingerprint(self) -> str:
        """What a trial's value depends on: constants and ranges, base, fidelities, weights, code."""
        return json.dumps({"constants": [c.__dict__ for c in self.constants],
                           "base": self.base.as_dict(), "study": to_dict(self.study),
                           "weights": to_dict(self.weights), "code": code_fingerprint()},
                          sort_keys=True)


def _lookup(config: Config, key: str):
    value = config
    for part in key.split("."):
        value = getattr(value, part)
    return value


def _constant(base: Config, key: str, entry) -> Constant:
    where = f"space.{key}"
    if not isinstance(entry, dict):
        raise ConfigError(f"config key '{where}': expected a mapping with low, high (and log or step)")
    unknown = sorted(set(entry) - {"low", "high", "log", "step"})
    if unknown:
        raise ConfigError(f"config key '{where}.{unknown[0]}': unknown; choices: high, log, low, step")
    if "low" not in entry or "high" not in entry:
        raise ConfigError(f"config key '{where}': needs low and high")
    low, high, log = entry["low"], entry["high"], entry.get("log", False)
    step = entry.get("step")
    for name, v in (("low", low), ("high", high), *((("step", step),) if "step" in entry else ())):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ConfigError(f"config key '{where}.{name}': expected a number, got {v!r}")
    if not isinstance(log, bool):
        raise ConfigError(f"config key '{where}.log': expected true or false, got {log!r}")
    if not low < high:
        raise ConfigError(f"config key '{where}': expected low < high, got [{low}, {high}]")
    if log and low <= 0:
        raise ConfigError(f"config key '{where}': log needs low > 0, got {low}")
    if step is not None:
        intervals = (high - low) / step if step > 0 else 0.0
        if (log or not 1 <= round(intervals) <= MAX_GRID
                or abs(intervals - round(intervals)) > 1e-9 * intervals):
            raise ConfigError(f"config key '{where}.step': expected a step that divides "
                              f"[{low}, {high}] into 1 to {MAX_GRID} whole intervals, on a "
                              "linear range")
    try:
        prior = _lookup(base, key)
    except AttributeError:
        overlay(base, nested(key, low))                  # names the unknown part and the choices
        raise ConfigError(f"config key '{key}': not a constant") from None
    if isinstance(prior, bool) or not isinstance(prior, float):
        raise ConfigError(f"config key '{where}': {key} is not a real-valued constant")
    grid = ((low, high) if step is None
            else [low + i * step for i in range(round((high - low) / step) + 1)])
    for v in grid:                                       # the range within the field's own bounds
        overlay(base, nested(key, float(v)))
    if not low <= prior <= high:
        raise ConfigError(f"config key '{where}': the a-priori value {prior:g} is outside "
                          f"the range [{low:g}, {high:g}]")
    if step is not None and min(abs(prior - v) for v in grid) > 1e-9 * step:
        raise ConfigError(f"config key '{where}': the a-priori value {prior:g} is not on the "
                          f"grid of step {step:g}")
    return Constant(key, float(low), float(high), log, prior,
                    None if step is None else float(step))


@names_its_file
def read_space(path: Path, seeds: int | None = None, duration: float | None = None) -> Space:
    """The space file: ``space`` (dotted key → low, high, log), ``study``, ``objective`` and
    ``validation`` sections, beside config sections that override hdsim's defaults."""
    data = read_yaml(path)
    entries = data.pop("space", None)
    if not isinstance(entries, dict) or not entries:
        raise ConfigError("config key 'space': expected a mapping of dotted keys to ranges")
    study = overlay(StudyParams(), data.pop("study", None), "study")
    weights = overlay(ObjectiveWeights(), data.pop("objective", None), "objective")
    validation = overlay(ValidationParams(), data.pop("validation", None), "validation")
    experiment_section(data, "compare", {"methods", "seeds"})   # a compare section is not used
    if seeds is not None:
        if seeds < 1:
            raise UsageError(f"--seeds: expected a whole number >= 1, got {seeds}")
        study = overlay(study, {"seeds": seeds}, "study")
    if duration is not None:                  # its range: cli.check_duration, and the field's
        study = overlay(study, {"duration": duration}, "study")
    # checked at the full length, not at 120 s (sim_dt 1e-6 with --duration 1)
    base = overlay(Config(), merged(data, sim={"duration": study.duration}))
    constants = tuple(_constant(base, str(k), v) for k, v in entries.items())
    fit = set(range(study.seeds))
    if fit & set(validation.seeds) or fit & set(validation.profile_seeds):
        raise ConfigError(f"config key 'validation.seeds': held-out seeds must not be fit seeds "
                          f"0..{study.seeds - 1}")
    if base.friction.profile.name == "random" and base.friction.profile.seed in validation.profiles:
        raise ConfigError("config key 'validation.profiles': the fit's own profile is among them")
    for key, members in (("study.members", study.members), ("validation.members", validation.members)):
        if len(set(members)) < len(members):
            raise ConfigError(f"config key '{key}': a member given more than once")
        if members and not has_members(base.friction.profile.name):
            raise ConfigError(f"config key '{key}': friction profile "
                              f"{base.friction.profile.name!r} has no family members")
    if not study.members and base.friction.profile.seed in validation.members:
        raise ConfigError("config key 'validation.members': the fit's own profile (member "
                          f"{base.friction.profile.seed}) is among them")
    if set(study.members) & set(validation.members):
        raise ConfigError("config key 'validation.members': held-out members must not be fit "
                          f"members {list(study.members)}")
    return Space(constants, base, data, study, weights, validation)


