"""The methods beyond the thesis (issue 17) against the thesis's fuzzy-wavelet (the command
is ``python -m experiments.beyond``): the cases of a beyond config, their runs through the
batch runner, beyond.csv and beyond.md with confidence intervals and paired tests."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats

from hdsim.cli import experiment_section, section_methods, section_seeds
from hdsim.config import Config, merged, names_its_file, read_yaml
from hdsim.params import ConfigError, overlay
from hdsim.sim.metrics import METRIC_NAMES

BASELINE = "fuzzy-wavelet"
CSV_COLUMNS = ("case", "method", "seed", "motor", *METRIC_NAMES)


@dataclass(frozen=True)
class Case:
    name: str
    config: Config
    methods: list[str]
    against: str        # the case whose fuzzy-wavelet is the baseline


@names_its_file
def read_beyond_config(path: Path, **overrides: dict) -> tuple[list[Case], int, Config]:
    """The cases (``overrides``, section → mapping, laid over the file's base and each case's
    config), seeds, the base config."""
    data = read_yaml(path)
    section = experiment_section(data, "beyond", {"seeds", "cases"})
    seeds = section_seeds(section, "beyond")
    base = overlay(Config(), merged(data, **overrides))
    specs = section.get("cases")
    if not isinstance(specs, list) or not specs:
        raise ConfigError("config key 'beyond.cases': expected a list of cases")
    cases: list[Case] = []
    for i, spec in enumerate(specs):
        key = f"beyond.cases[{i}]"
        if not isinstance(spec, dict) or "name" not in spec or "methods" not in spec:
            raise ConfigError(f"config key '{key}': expected a mapping with name and methods")
        unknown = sorted(set(spec) - {"name", "config", "methods", "against"})
        if unknown:
            raise ConfigError(f"config key '{key}.{unknown[0]}': unknown; "
                              "choices: against, config, methods, name")
        name = str(spec["name"])
        against = str(spec.get("against", name))
        cases.append(Case(name, overlay(base, merged(spec.get("config") or {}, **overrides)),
                          section_methods(spec, key, []), against))
    names = [c.name for c in cases]
    for i, c in enumerate(cases):
        if names.count(c.name) > 1:
            raise ConfigError(f"config key 'beyond.cases[{i}].name': {c.name!r} given twice")
        target = cases[names.index(c.against)] if c.against in names else None
        if target is None or BASELINE not in target.methods:
            raise ConfigError(f"config key 'beyond.cases[{i}].against': no case {c.against!r} "
                              f"with {BASELINE} among its methods")
    return cases, seeds, base


def plan(cases: list[Case], seeds: int, out: Path) -> tuple[list, list]:
    """The (case, method, seed) and the Job of every run."""
    from hdsim.sim.batch import Job

    keys, jobs = [], []
    for c in cases:
        base_seed = c.config.sim.seed
        for m in c.methods:
            for k in range(seeds):
                seed = base_seed + k
                keys.append((c.name, m, seed))
                folder = out / "runs" / c.name.replace(" ", "_") / m / f"seed{seed}"
                jobs.append(Job(overlay(c.config, {"sim": {"seed": seed}}), m, folder))
    return keys, jobs


def result_files(jobs: list, out: Path) -> list[Path]:
    """Every file the beyond experiment of ``jobs`` writes under ``out``."""
    from hdsim.sim.batch import run_files

    return [*run_files(jobs), out / "beyond.csv", out / "beyond.md"]


def beyond(cases: list[Case], seeds: int, out: Path, workers: int, scheduler: str | None = None) -> int:
    from hdsim.sim.batch import run_jobs
    from hdsim.sim.io import replace_results, write_csv, write_text

    keys, jobs = plan(cases, seeds, out)
    results = run_jobs(jobs, out / "cache", "beyond", workers, scheduler)
    rows = [{"case": case, "method": m, "seed": seed, "motor": r["motor"],
             **{k: r[k] for k in METRIC_NAMES}}
            for (case, m, seed), res in zip(keys, results, strict=True) for r in res.metrics]
    write_csv(out / "beyond.csv", rows, CSV_COLUMNS)
    table = (f"# hdsim beyond the thesis\n\n{seeds} seeds per method from seed "
             f"{cases[0].config.sim.seed}, both motors; PI index = mean e² in counts (eq 52) over "
             f"the whole run, per seed the mean of both motors.\n\n" + beyond_table(rows, cases))
    write_text(out / "beyond.md", table)
    replace_results(out, result_files(jobs, out))
    print(table, end="")
    print(f"wrote {out}")
    return 0


def beyond_table(rows: list[dict], cases: list[Case]) -> str:
    """Markdown: per case and method the PI index over seeds (mean, 95 % CI), the paired
    difference to the baseline's fuzzy-wavelet (mean, 95 % CI, t-test p), the nodes."""
    per_seed: dict[tuple[str, str], dict[int, list[float]]] = {}
    nodes: dict[tuple[str, str], list[float]] = {}
    for r in rows:
        per_seed.setdefault((r["case"], r["method"]), {}).setdefault(r["seed"], []).append(r["pi_index"])
        nodes.setdefault((r["case"], r["method"]), []).append(r["avg_nodes_last20s"])
    pi = {k: np.array([np.mean(v) for _, v in sorted(d.items())]) for k, d in per_seed.items()}

    def ci(x: np.ndarray) -> float:
        return float(stats.t.ppf(0.975, len(x) - 1) * np.std(x, ddof=1) / np.sqrt(len(x)))

    lines = ["| case (run length) | method | PI index, mean ± 95 % CI | Δ vs fuzzy-wavelet, "
             "mean ± 95 % CI | paired t-test p | nodes (last 20 s) |", "|---|---|---|---|---|---|"]
    for c in cases:
        base = pi[(c.against, BASELINE)]
        for m in c.methods:
            x = pi[(c.name, m)]
            label = m if c.against == c.name else f"{m} (vs {c.against}'s {BASELINE})"
            if c.against == c.name and m == BASELINE:
                diff = p = "—"
            else:
                d = x - base
                diff = f"{np.mean(d):+.2f} ± {ci(d):.2f}"
                p = "identical" if not np.any(d) else f"{stats.ttest_rel(x, base).pvalue:.2g}"
            lines.append(f"| {c.name} ({c.config.sim.duration:g} s) | {label} | "
                         f"{np.mean(x):.2f} ± {ci(x):.2f} | {diff} | {p} | "
                         f"{np.mean(nodes[(c.name, m)]):.1f} |")
    return "\n".join(lines) + "\n"

