"""A grid over any config keys × seeds, for every method (the command is ``python -m
experiments.sweep``): the grid file read and checked, the runs planned and run through the
batch runner, sweep.csv and one figure per metric and key."""


from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np

from hdsim.cli import experiment_section, section_methods, section_seeds
from hdsim.config import Config, merged, names_its_file, read_yaml
from hdsim.controllers.python_api import folder_name
from hdsim.params import ConfigError, overlay, short

PLOTTED = ("pi_index", "avg_nodes_last20s", "max_abs_e_counts", "sliding_fraction")  # a figure each
MAX_RUNS = 10_000


def nested(dotted: str, value) -> dict:
    """"a.b.c", v → {"a": {"b": {"c": v}}}."""
    out: dict = value
    for part in reversed(dotted.split(".")):
        out = {part: out}
    return out


@names_its_file
def read_grid(path: Path, **overrides: dict) -> tuple[Config, list[str], int, dict[str, list]]:
    """The file's base config (``overrides``, section → mapping, laid over it), methods, seeds
    and grid, every grid value checked."""
    data = read_yaml(path)
    section = experiment_section(data, "sweep", {"methods", "seeds", "grid"})
    methods = section_methods(section, "sweep", ["fuzzy-wavelet"])
    seeds = section_seeds(section, "sweep")
    grid = section.get("grid")
    if not isinstance(grid, dict) or not grid:
        raise ConfigError("config key 'sweep.grid': expected a mapping of dotted keys to lists")
    base = overlay(Config(), merged(data, **overrides))
    runs = len(methods) * seeds
    for key, values in grid.items():
        if not isinstance(key, str) or not isinstance(values, list) or not values:
            raise ConfigError(f"config key 'sweep.grid.{short(key)}': expected a list of values")
        for v in values:                    # every value checked before anything runs
            overlay(base, nested(key, v))
        runs *= len(values)
    if runs > MAX_RUNS:
        raise ConfigError(f"config key 'sweep.grid': {runs} runs, more than {MAX_RUNS}")
    return base, methods, seeds, grid


def _label(value, index: int) -> str:
    """A grid value in a folder name: itself if a number or a short word, else its index."""
    text = str(value)
    plain = isinstance(value, (int, float, str)) and len(text) <= 40 and "/" not in text
    return text if plain else f"#{index}"


def plan(base: Config, methods, seeds: int, grid, out: Path) -> tuple[list[tuple], list]:
    """(method, grid point, seed) and the Job of every run. The seeds of a grid point are
    its sim.seed and the seeds - 1 after it: a grid over sim.seed sets that first seed."""
    from hdsim.sim.batch import Job

    keys = list(grid)
    points = list(itertools.product(*(range(len(grid[k])) for k in keys)))   # value indices
    cases, jobs = [], []
    for method, point, k in itertools.product(methods, points, range(seeds)):
        config = base
        for key, i in zip(keys, point, strict=True):
            config = overlay(config, nested(key, grid[key][i]))
        seed = config.sim.seed + k
        config = overlay(config, {"sim": {"seed": seed}})
        label = "_".join(f"{key.split('.')[-1]}={_label(grid[key][i], i)}"
                         for key, i in zip(keys, point, strict=True))
        cases.append((method, point, seed))
        jobs.append(Job(config, method, out / "runs" / folder_name(method) / label / f"seed{seed}"))
    return cases, jobs


def result_files(jobs: list, grid: dict, out: Path) -> list[Path]:
    """Every file a sweep of ``jobs`` over ``grid`` writes under ``out``: its runs', sweep.csv
    and a figure per plotted metric and key."""
    from hdsim.sim.batch import run_files

    figures = [out / "figures" / f"{metric}_vs_{key}.png" for metric, key in itertools.product(PLOTTED, grid)]
    return [*run_files(jobs), out / "sweep.csv", *figures]


def sweep(cases, jobs, methods, grid, out: Path, workers: int, scheduler) -> int:
    from hdsim.sim.batch import run_files, run_jobs
    from hdsim.sim.io import replace_results, write_csv
    from hdsim.sim.metrics import METRIC_NAMES

    keys = list(grid)
    results = run_jobs(jobs, out / "cache", "sweep", workers, scheduler)
    rows = []
    for (method, point, seed), result in zip(cases, results, strict=True):
        for m in result.metrics:
            rows.append({"method": method, "seed": seed, "motor": m["motor"],
                         **{key: grid[key][i] for key, i in zip(keys, point, strict=True)},
                         **{name: m[name] for name in METRIC_NAMES}})
    write_csv(out / "sweep.csv", rows, ["method", "seed", "motor", *keys, *METRIC_NAMES])
    made = plot(rows, methods, keys, grid, out / "figures")
    replace_results(out, [*run_files(jobs), out / "sweep.csv", *made])
    print(f"{len(jobs)} runs, {len(rows)} rows; wrote {out / 'sweep.csv'} and {len(made)} figures")
    return 0


def _finite_mean(values) -> float:
    finite = [v for v in values if v is not None and np.isfinite(v)]
    return float(np.mean(finite)) if finite else float("nan")


def plot(rows, methods, keys, grid, folder: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hdsim.sim.io import atomic_write

    made = []
    for metric, key in itertools.product(PLOTTED, keys):
        fig, ax = plt.subplots(figsize=(6, 3.6))
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in grid[key])
        x = grid[key] if numeric else list(range(len(grid[key])))   # else one tick per value
        for method in methods:
            values = [_finite_mean([r[metric] for r in rows
                                    if r["method"] == method and r[key] == v])
                      for v in grid[key]]
            ax.plot(x, values, "o-", label=method)
        if not numeric:
            ax.set_xticks(x, [short(v, 20) for v in grid[key]], fontsize=7)
        ax.set_xlabel(key)
        ax.set_ylabel(metric)
        if metric == "pi_index":
            ax.set_yscale("log")
        ax.legend(fontsize=8)
        fig.tight_layout()
        path = folder / f"{metric}_vs_{key}.png"
        atomic_write(path, lambda p, fig=fig: fig.savefig(p, format="png", dpi=100))
        plt.close(fig)
        made.append(path)
    return made

