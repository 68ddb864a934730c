"""The whole configuration of a run: every part's parameters, overridden from YAML."""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from hdsim.controllers.adaptive import AdaptiveParams
from hdsim.controllers.openloop import OpenLoopParams
from hdsim.controllers.pi import PIDParams, PILoopShapedParams, pi_gains
from hdsim.controllers.reference import ReferenceParams
from hdsim.controllers.tip_path import check_path
from hdsim.friction import FrictionParams
from hdsim.inputs import check_values, read_text
from hdsim.loop_layout import SERIES, SNAPSHOT_PERIOD_S
from hdsim.network.bases import BASES, LAYOUTS, NetworkParams
from hdsim.params import ConfigError, overlay, short, to_dict
from hdsim.plant import PlantParams, SimParams
from hdsim.plant.faults import MAX_FAULTS, FaultParams
from hdsim.structural import FuzzyParams, SannerParams, StaticParams

MAX_NODES = 2048             # nodes of one network: its weight bounds sample 4096 points × nodes
MAX_TABLE = 2**23           # entries of a network's lookup table: encoder counts × nodes (64 MB)
MAX_SAMPLES = 3_600_000     # control samples of a run (an hour at 1 kHz)
MAX_SUBSTEPS = 14_400_000   # physics substeps of a run (an hour at 4 kHz)
MAX_RECORD_BYTES = 2**30    # what a run records in memory (time series and network snapshots)


@dataclass(frozen=True)
class Config:
    sim: SimParams = field(default_factory=SimParams)
    plant: PlantParams = field(default_factory=PlantParams)
    friction: FrictionParams = field(default_factory=FrictionParams)
    reference: ReferenceParams = field(default_factory=ReferenceParams)
    adaptive: AdaptiveParams = field(default_factory=AdaptiveParams)
    network: NetworkParams = field(default_factory=NetworkParams)
    fuzzy: FuzzyParams = field(default_factory=FuzzyParams)
    sanner: SannerParams = field(default_factory=SannerParams)
    static: StaticParams = field(default_factory=StaticParams)
    pi_loopshaped: PILoopShapedParams = field(default_factory=PILoopShapedParams)
    pid: PIDParams = field(default_factory=PIDParams)
    openloop: OpenLoopParams = field(default_factory=OpenLoopParams)
    faults: tuple[FaultParams, ...] = field(default=(), metadata={"max_items": MAX_FAULTS})  # combined

    def as_dict(self) -> dict[str, Any]:
        return to_dict(self)

    def files(self) -> dict[str, Path]:
        """The files a run of this configuration reads by path (config key → path): its
        results depend on their contents, which the values here do not show."""
        from hdsim.structural.tables import user_file

        files = {}
        if (rules := user_file(self.fuzzy.rules)) is not None:
            files["fuzzy.rules"] = rules
        if self.reference.kind == "tip-path" and self.reference.path.shape == "csv":
            files["reference.path.csv"] = Path(self.reference.path.csv)
        return files

    def file_digests(self) -> dict[str, str]:
        """SHA-256 of each of ``files()``; ConfigError naming the key for one that is not a
        readable regular file (a pipe or a device: no contents to key a result by)."""
        from hdsim import file_digest

        digests = {}
        for key, path in self.files().items():
            try:
                digests[key] = file_digest(path)
            except OSError as exc:
                raise ConfigError(f"config key '{key}': cannot read {path} "
                                  f"({exc.strerror or exc})") from None
        return digests

    def check(self, prefix: str = "") -> None:
        """Limits across sections: a run's length, and the size of the largest network any
        controller would build with these settings (its table and its recording)."""
        sim = self.sim
        if self.reference.kind == "tip-path":      # a CSV path read here, not once simulating
            check_path(self.reference.path, sim.ctrl_dt)
        samples = sim.duration / sim.ctrl_dt
        if samples < 1:
            raise ConfigError(f"config key 'sim.duration': {sim.duration:g} s is shorter than one "
                              f"control step (sim.ctrl_dt = {sim.ctrl_dt:g} s)")
        if samples > MAX_SAMPLES or sim.duration / sim.sim_dt > MAX_SUBSTEPS:
            raise ConfigError(f"config key 'sim.duration': {sim.duration:g} s is more than "
                              f"{MAX_SAMPLES} control samples or {MAX_SUBSTEPS} physics substeps")
        if self.friction.model == "lugre":    # the bristles' spring is explicit per substep
            # semi-implicit Euler on the stuck rotor, its damping implicit: stable while
            # (√(σ0/J_m)·dt)² < 4 + 2γ, γ = (σ1 + b + K_m K_b/R_0)·dt/J_m
            j_m, dt = self.plant.rotor_inertia, sim.sim_dt
            spring = self.friction.lugre_stiffness / j_m * dt**2
            bound = 4.0 + 2.0 * (self.friction.lugre_damping + self.plant.motor_damping) * dt / j_m
            if spring >= bound:
                raise ConfigError(f"config key 'friction.lugre_stiffness': the stuck rotor's bristle "
                                  f"spring (σ0/J_m)·sim.sim_dt² = {spring:.3g} is not below "
                                  f"{bound:.3g}, which the substep cannot follow (lower σ0 or "
                                  "sim.sim_dt, or raise σ1)")
        try:                                  # the PI's gains as catalog.py computes them
            pi_gains(self.pi_loopshaped, sim.compute_delay + 0.5 * sim.ctrl_dt)
        except ValueError as exc:
            raise ConfigError(f"config key 'pi_loopshaped.phase_margin_deg': with "
                              f"pi_loopshaped.integral_ratio = {self.pi_loopshaped.integral_ratio:g}, "
                              f"no PI gains ({exc})") from None
        most = self._check_networks()
        snapshots = samples / max(1, round(SNAPSHOT_PERIOD_S / sim.ctrl_dt))
        record = samples * (len(SERIES) * 2 + 1) * 8 + snapshots * 2 * most * 9   # float + bool
        if record > MAX_RECORD_BYTES:
            raise ConfigError(f"config key 'sim.duration': a run of {sim.duration:g} s with {most} "
                              f"nodes would record {record / 2**20:.0f} MB, more than "
                              f"{MAX_RECORD_BYTES // 2**20} MB")


    def _check_networks(self) -> int:
        """Refuse a network of any basis on any layout with more than MAX_NODES nodes, then
        one whose tables (Ψ at each encoder count, B on the velocity grid) hold more than
        MAX_TABLE entries, from each basis's declared counts (nothing built); the most nodes."""
        net, counts = self.network, self.plant.encoder_counts
        sizes = []                               # (basis, layout, nodes, velocity rows, keys)
        for kind in BASES.names():
            info = BASES.info(kind)
            layouts = {info.sized_by(layout): layout for layout in reversed(LAYOUTS)}
            for keys, layout in layouts.items():
                where = f"{kind} basis" + (f" ({layout})" if len(layouts) > 1 else "")
                sizes.append((where, info.count(net, layout), info.velocity_rows(net),
                              [f"network.{f}" for f in keys]))
        for where, n, _, keys in sizes:
            if n > MAX_NODES:
                raise ConfigError(f"{_keys(keys)}: the {where} would have {n} nodes, more than "
                                  f"{MAX_NODES}")
        for where, n, rows, keys in sizes:
            if n * (counts + rows) > MAX_TABLE:
                keys = ["plant.encoder_counts", *keys, *(["network.velocity_bins"] * (rows > 1))]
                raise ConfigError(f"{_keys(keys)}: the {where} would tabulate {n} nodes × "
                                  f"({counts} counts + {rows} velocity rows) = "
                                  f"{n * (counts + rows)} entries, more than {MAX_TABLE}")
        return max(n for _, n, _, _ in sizes)


def _keys(keys: list[str]) -> str:
    return f"config key{'s' * (len(keys) > 1)} {', '.join(map(repr, keys))}"


MAX_FILE_BYTES = 10 * 2**20   # a config file larger than this is not a config file
MAX_VALUES = 100_000          # values a config may expand to (YAML aliases share, we count)


class _UniqueKeyLoader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
    """The safe loader (libyaml's C parser where present) that rejects a repeated key."""

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = self.construct_object(key_node, deep=deep)
            try:
                duplicate = key in seen
                seen.add(key)
            except TypeError:                                  # unhashable: the base says so
                continue
            if duplicate:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {short(key)}", key_node.start_mark)
        return super().construct_mapping(node, deep=deep)


def read_yaml(path: str | Path) -> dict[str, Any]:
    """A YAML mapping read with the safe loader; any problem is a one-line ConfigError."""
    text = read_text(path, f"config file '{path}'", MAX_FILE_BYTES)
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None)
        what = f": {problem}" if problem and problem.startswith("duplicate key") else ""
        raise ConfigError(f"config file '{path}': not valid YAML{where}{what}") from None
    except RecursionError:
        raise ConfigError(f"config file '{path}': nested too deeply") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"config file '{path}': expected a mapping of sections at the top")
    check_values(data, f"config file '{path}'", MAX_VALUES)
    return data


@contextmanager
def naming_file(path: str | Path | None) -> Iterator[None]:
    """A ConfigError the block raises about a key ("config key 'sim.durtion': unknown") names
    the config file ``path`` first, as the user typed it; None (the defaults): as it is."""
    try:
        yield
    except ConfigError as exc:
        if path is None or not str(exc).startswith("config key "):
            raise
        raise ConfigError(f"config file '{path}': {exc}") from None


def names_its_file(read: Callable) -> Callable:
    """Decorator of a reader whose first argument is a config file's path: its errors about
    a key name the file (``naming_file``)."""
    @functools.wraps(read)
    def reader(*args, **kwargs):
        with naming_file(args[0] if args else kwargs.get("path")):
            return read(*args, **kwargs)

    return reader


def merged(data: dict[str, Any], **sections: dict[str, Any]) -> dict[str, Any]:
    """A config mapping (as read from YAML) with ``sections`` (section → mapping: the command
    line's values) laid over it, so that both are checked at once: a value that is valid only
    with the command line's (sim_dt 1e-6 with --duration 1) is not refused for the file's or
    the default (120 s). What is not a mapping is left for overlay to refuse."""
    if not isinstance(data, dict):
        return data
    out = dict(data)
    for section, values in sections.items():
        current = out.get(section) or {}
        if values:
            out[section] = {**current, **values} if isinstance(current, dict) else current
    return out


@names_its_file
def load_config(path: str | Path | None = None, **overrides: dict[str, Any]) -> Config:
    """The defaults, then the YAML file at ``path``, then ``overrides``, laid over each other
    and checked.

    Args:
        path: a YAML file of sections (``sim:``, ``plant:``, …) overriding the defaults;
            None: the defaults alone.
        **overrides: per section, a mapping laid over the file's, e.g.
            ``sim={"duration": 5.0, "seed": 1}``.

    Returns:
        The checked ``Config`` (frozen; every field within its bounds).

    Raises:
        ConfigError: an unreadable or malformed file, an unknown section or key, or a value
            of the wrong type or out of its bounds (the message names the key and the bound).
    """
    return overlay(Config(), merged(read_yaml(path) if path is not None else {}, **overrides))
