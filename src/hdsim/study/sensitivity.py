"""Global sensitivity of the thesis's table to the constants it leaves open (SALib; the
command is ``python -m experiments.sensitivity``): Morris screening of every constant of a
space file, then Sobol indices of the ones that matter most, each point every method on
short runs through the calibration's objective (hdsim.study.objective), cached like the
study. SALib is imported where used: the study extra."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from hdsim.cli import UsageError
from hdsim.sim.batch import cluster
from hdsim.study.objective import (
    METHODS,
    NETWORKS,
    evaluate,
    objective_terms,
    with_duration,
)
from hdsim.study.space import Space

OUTPUTS = (*(f"log10_pi_{m}" for m in METHODS), *(f"nodes_{m}" for m in NETWORKS),
           "inversions", "objective")


def problem(space: Space, keys: list[str]) -> dict:
    """SALib's problem over ``keys``: bounds in the value, or in log10 of it for a log range."""
    by_key = {c.key: c for c in space.constants}
    bounds = [[math.log10(by_key[k].low), math.log10(by_key[k].high)] if by_key[k].log
              else [by_key[k].low, by_key[k].high] for k in keys]
    return {"num_vars": len(keys), "names": list(keys), "bounds": bounds}


def to_params(space: Space, keys: list[str], row: np.ndarray) -> dict[str, float]:
    """One sample row → constants (the ones not in ``keys`` at their a-priori values)."""
    params = {c.key: c.prior for c in space.constants}
    by_key = {c.key: c for c in space.constants}
    for k, u in zip(keys, row, strict=True):
        c = by_key[k]
        value = 10.0 ** u if c.log else float(u)
        if c.step is not None:                                        # the nearest grid point
            value = c.low + round((value - c.low) / c.step) * c.step
        params[k] = min(max(value, c.low), c.high)                    # rounding at the ends
    return params


def outputs(space: Space, samples: np.ndarray, keys: list[str], seeds: list[int], duration: float,
            out: Path, address: str | None, desc: str) -> np.ndarray:
    """(points, outputs): OUTPUTS of every sample row."""
    configs = [with_duration(space.config(to_params(space, keys, row)), duration) for row in samples]
    rows = evaluate(configs, space.fit_runs(len(seeds)), out, address, desc)
    y = np.empty((len(configs), len(OUTPUTS)))
    for i, trial_runs in enumerate(rows):
        terms = objective_terms(trial_runs, space.weights)
        y[i] = [*(math.log10(min(max(terms[f"pi_{m}"], 1e-3), 1e9))
                  if math.isfinite(terms[f"pi_{m}"]) else 9.0 for m in METHODS),
                *(terms[f"nodes_{m}"] for m in NETWORKS), terms["inversions"], terms["objective"]]
    return y


MAX_RUNS = 100_000     # runs of one analysis (the calibration's 100 trials are about 3000)


def check_counts(space: Space, seeds: int, trajectories: int, samples: int, top: int) -> None:
    """The counts typed for an analysis of ``space``, together: each in its range, and the
    runs they make (Morris's R (k + 1) points and Sobol's N (top + 2), each of every method on
    every seed) at most MAX_RUNS; else a UsageError naming the option, before anything runs."""
    for name, value in (("seeds", seeds), ("trajectories", trajectories), ("top", top)):
        if value < 1:
            raise UsageError(f"--{name}: expected a whole number >= 1, got {value}")
    if samples < 2 or samples & (samples - 1):
        raise UsageError(f"--samples: expected a power of 2 >= 2, got {samples}")
    if top > len(space.constants):
        raise UsageError(f"--top: the space has only {len(space.constants)} constants")
    points = trajectories * (len(space.constants) + 1) + samples * (top + 2)
    per_point = seeds * (len(space.study.members) or 1)   # every seed of every fit member
    runs = points * len(METHODS) * per_point
    if runs > MAX_RUNS:
        raise UsageError(f"--trajectories {trajectories}, --samples {samples}, --seeds {seeds}: "
                         f"{points} points × {len(METHODS)} methods × {per_point} runs is {runs} "
                         f"runs, more than {MAX_RUNS}")


def morris(space: Space, trajectories: int, seeds: list[int], duration: float, out: Path,
           address: str | None) -> list[dict]:
    """Rows (constant, output, mu_star, mu_star_conf, sigma, mu_star_norm) of Morris screening;
    mu_star_norm = mu* over the largest mu* of that output."""
    from SALib.analyze import morris as analyze
    from SALib.sample import morris as sample

    keys = [c.key for c in space.constants]
    prob = problem(space, keys)
    x = sample.sample(prob, trajectories, num_levels=4, seed=0)
    y = outputs(space, x, keys, seeds, duration, out, address,
                f"Morris: {len(x)} points × {len(METHODS)} methods")
    rows = []
    for j, name in enumerate(OUTPUTS):
        res = analyze.analyze(prob, x, y[:, j], num_levels=4, seed=0)
        top = max(float(np.max(res["mu_star"])), 1e-300)
        for i, k in enumerate(keys):
            rows.append({"constant": k, "output": name, "mu_star": float(res["mu_star"][i]),
                         "mu_star_conf": float(res["mu_star_conf"][i]),
                         "sigma": float(res["sigma"][i]),
                         "mu_star_norm": float(res["mu_star"][i]) / top})
    return rows


def important(rows: list[dict], top: int) -> list[str]:
    """The ``top`` constants of largest normalized mu* over all outputs."""
    score: dict[str, float] = {}
    for r in rows:
        score[r["constant"]] = max(score.get(r["constant"], 0.0), r["mu_star_norm"])
    return sorted(score, key=lambda k: (-score[k], k))[:top]


def sobol(space: Space, keys: list[str], samples: int, seeds: list[int], duration: float,
          out: Path, address: str | None) -> list[dict]:
    """Rows (constant, output, S1, S1_conf, ST, ST_conf); NaN where the output is constant."""
    from SALib.analyze import sobol as analyze
    from SALib.sample import sobol as sample

    prob = problem(space, keys)
    x = sample.sample(prob, samples, calc_second_order=False, seed=0)
    y = outputs(space, x, keys, seeds, duration, out, address,
                f"Sobol: {len(x)} points × {len(METHODS)} methods")
    rows = []
    for j, name in enumerate(OUTPUTS):
        if np.ptp(y[:, j]) == 0:
            res = {f: [math.nan] * len(keys) for f in ("S1", "S1_conf", "ST", "ST_conf")}
        else:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                res = analyze.analyze(prob, y[:, j], calc_second_order=False, seed=0)
        for i, k in enumerate(keys):
            rows.append({"constant": k, "output": name,
                         **{f: float(res[f][i]) for f in ("S1", "S1_conf", "ST", "ST_conf")}})
    return rows


def _short(output: str) -> str:
    return (output.replace("log10_pi_", "PI ").replace("nodes_", "n ").replace("fuzzy-", "")
            .replace("sanner-wavelet", "sanner"))


def heatmap(rows: list[dict], value: str, keys: list[str], title: str, path: Path,
            label: str | None = None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hdsim.sim.io import atomic_write

    grid = np.full((len(keys), len(OUTPUTS)), np.nan)
    for r in rows:
        grid[keys.index(r["constant"]), OUTPUTS.index(r["output"])] = r[value]
    fig, ax = plt.subplots(figsize=(1.0 + 0.85 * len(OUTPUTS), 1.2 + 0.42 * len(keys)))
    im = ax.imshow(np.clip(grid, 0.0, 1.0), cmap="viridis", vmin=0.0, vmax=1.0, aspect="auto")
    for i in range(len(keys)):
        for j in range(len(OUTPUTS)):
            if np.isfinite(grid[i, j]):
                ax.text(j, i, f"{grid[i, j]:.2f}", ha="center", va="center", fontsize=7,
                        color="white" if grid[i, j] < 0.6 else "black")
    ax.set_xticks(range(len(OUTPUTS)), [_short(o) for o in OUTPUTS], rotation=40, ha="right",
                  fontsize=8)
    ax.set_yticks(range(len(keys)), keys, fontsize=8)
    ax.set_title(title, fontsize=9)
    fig.colorbar(im, ax=ax, label=label or value)
    fig.tight_layout()
    atomic_write(path, lambda p: fig.savefig(p, format="png", dpi=110))
    plt.close(fig)


def markdown(morris_rows: list[dict], sobol_rows: list[dict], chosen: list[str], keys: list[str],
             header: str) -> str:
    def cell(v: float) -> str:
        return "—" if not math.isfinite(v) else f"{v:.2f}"

    lines = [header, "", "## Morris screening: μ* normalized per output (1 = the constant that "
             "moves it most)", "", "| constant | " + " | ".join(_short(o) for o in OUTPUTS) + " |",
             "|---|" + "---|" * len(OUTPUTS)]
    for k in keys:
        got = {r["output"]: r["mu_star_norm"] for r in morris_rows if r["constant"] == k}
        lines.append(f"| {k} | " + " | ".join(cell(got[o]) for o in OUTPUTS) + " |")
    largest = {o: max(r["mu_star"] for r in morris_rows if r["output"] == o) for o in OUTPUTS}
    lines.append("| *largest μ\\* (output's units)* | " + " | ".join(f"{largest[o]:.3g}" for o in OUTPUTS)
                 + " |")
    lines += ["", f"## Sobol indices of {', '.join(chosen)}: total order S_T (first order S_1)", "",
              "| constant | " + " | ".join(_short(o) for o in OUTPUTS) + " |",
              "|---|" + "---|" * len(OUTPUTS)]
    for k in chosen:
        got = {r["output"]: r for r in sobol_rows if r["constant"] == k}
        lines.append(f"| {k} | " + " | ".join(
            f"{cell(got[o]['ST'])} ({cell(got[o]['S1'])})" for o in OUTPUTS) + " |")
    return "\n".join(lines) + "\n"


def result_files(out: Path) -> list[Path]:
    """Every file a sensitivity analysis writes under ``out`` (its cache/ aside)."""
    return [out / n for n in ("morris.csv", "sobol.csv", "sensitivity.md", "figures/morris.png",
                              "figures/sobol.png")]


def sensitivity(space: Space, out: Path, workers: int, scheduler: str | None, duration: float,
                seeds: int, trajectories: int, samples: int, top: int) -> int:
    """Morris screening of every constant of ``space`` (``trajectories``), then Sobol indices
    (``samples`` base samples) of the ``top`` that matter most, runs of ``duration`` s on
    seeds 0..``seeds``−1: the files of the command's docstring under ``out``."""
    from hdsim.sim.io import write_csv, write_text

    runs_seeds = list(range(seeds))
    keys = [c.key for c in space.constants]
    with cluster(workers, scheduler) as address:
        m_rows = morris(space, trajectories, runs_seeds, duration, out, address)
        chosen = important(m_rows, top)
        s_rows = sobol(space, chosen, samples, runs_seeds, duration, out, address)
    write_csv(out / "morris.csv", m_rows, list(m_rows[0]))
    write_csv(out / "sobol.csv", s_rows, list(s_rows[0]))
    n_morris = trajectories * (len(keys) + 1)
    n_sobol = samples * (len(chosen) + 2)
    header = (f"# Sensitivity of the table to the open constants\n\n{len(keys)} constants over the "
              f"ranges of the space file; runs of {duration:g} s on seed(s) {runs_seeds}"
              f"{f' of members {list(space.study.members)}' if space.study.members else ''}, both motors, "
              f"every method. Morris: {trajectories} trajectories ({n_morris} points); Sobol: "
              f"{samples} base samples of the {len(chosen)} constants that matter most "
              f"({n_sobol} points), the others at their a-priori values. Outputs: log10 of each "
              f"method's PI index, each network's node count (n), the inversions of the thesis's "
              f"ranking and the calibration's objective.")
    text = markdown(m_rows, s_rows, chosen, keys, header)
    write_text(out / "sensitivity.md", text)
    heatmap(m_rows, "mu_star_norm", keys, "Morris screening: μ* / largest μ* of each output",
            out / "figures" / "morris.png", "normalized μ*")
    heatmap(s_rows, "ST", chosen, "Sobol total-order index S_T", out / "figures" / "sobol.png", "S_T")
    print(text, end="")
    print(f"wrote {out}")
    return 0

