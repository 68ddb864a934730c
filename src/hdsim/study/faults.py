"""Every method under every fault of a faults config (the command is ``python -m
experiments.faults``): the cases read, their runs through the batch runner, the measured and
the true error of each motor hit, faults.csv and faults.md."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from hdsim.cli import experiment_section, section_methods
from hdsim.config import Config, merged, names_its_file, read_yaml
from hdsim.controllers.python_api import folder_name
from hdsim.params import ConfigError, overlay
from hdsim.plant.faults import MAX_FAULTS, FaultParams

COLUMNS = ("method", "fault", "motor", "pi_index", "max_abs_e_counts", "pi_index_true",
           "max_abs_e_true_counts", "sliding_fraction", "bounded", "diverged")
Case = tuple[FaultParams, ...]   # the faults of one run, combined


def fault_name(f: FaultParams) -> str:
    detail = {"encoder-glitch": f"{f.glitch_counts:+d} counts",
              "encoder-dropout": f"{f.duration:g} s", "velocity-loss": f"{f.duration:g} s",
              "stuck-dac": f"{f.duration:g} s", "resistance-step": f"×{f.resistance_ratio:g}",
              "payload": f"+{f.payload_mass:g} kg"}.get(f.kind)
    where = "" if f.kind in ("none", "payload") else f" (motor {f.motor})"
    return (f.kind if detail is None else f"{f.kind} {detail}") + where


def case_name(case: Case) -> str:
    return " + ".join(fault_name(f) for f in case) or "none"


def case_motors(case: Case) -> list[int]:
    """The motors a case hits (a payload or no fault: motor 1)."""
    return sorted({f.motor for f in case if f.kind not in ("none", "payload")}) or [1]


@names_its_file
def read_config(path: Path, **overrides: dict) -> tuple[Config, list[str], list[Case]]:
    """The file's config (``overrides``, section → mapping, laid over it), methods, cases."""
    data = read_yaml(path)
    section = experiment_section(data, "experiment", {"methods", "faults"})
    methods = section_methods(section, "experiment", ["fuzzy-wavelet", "pi"])
    specs = section.get("faults", [{"kind": "none"}])
    if not isinstance(specs, list) or not specs:
        raise ConfigError("config key 'experiment.faults': expected a list of faults")
    cases = []
    for i, spec in enumerate(specs):
        key = f"experiment.faults[{i}]"
        combined = spec if isinstance(spec, list) else [spec]
        if not combined or len(combined) > MAX_FAULTS:
            raise ConfigError(f"config key '{key}': expected a fault or a list of 1 to {MAX_FAULTS}")
        cases.append(tuple(overlay(FaultParams(), f, f"{key}[{j}]") for j, f in enumerate(combined)))
    return overlay(Config(), merged(data, **overrides)), methods, cases


def true_error_counts(folder: Path, motor: int, counts_per_rad: float) -> np.ndarray:
    """True motor angle in counts − reference, per sample, from a run's timeseries.parquet."""
    table = pq.read_table(folder / "timeseries.parquet", columns=["motor", "q_m_rad", "x_m_counts"])
    mine = table["motor"].to_numpy() == motor
    return (table["q_m_rad"].to_numpy()[mine] * counts_per_rad
            - table["x_m_counts"].to_numpy()[mine])


def plan(config: Config, methods: list[str], cases: list[Case], out: Path) -> tuple[list, list]:
    """The (method, case index) and the Job of every run."""
    from hdsim.sim.batch import Job

    keys = [(m, k) for m in methods for k in range(len(cases))]
    return keys, [Job(overlay(config, {"faults": [asdict(f) for f in cases[k]]}), m,
                      out / "runs" / folder_name(m) / f"fault{k}") for m, k in keys]


def result_files(jobs: list, out: Path) -> list[Path]:
    """Every file the faults experiment of ``jobs`` writes under ``out``."""
    from hdsim.sim.batch import run_files

    return [*run_files(jobs), out / "faults.csv", out / "faults.md"]


def run(config: Config, methods: list[str], cases: list[Case], out: Path, workers: int,
        scheduler: str | None = None) -> int:
    from hdsim.sim.batch import run_jobs
    from hdsim.sim.io import replace_results, write_csv, write_text
    from hdsim.sim.metrics import pi_index

    keys, jobs = plan(config, methods, cases, out)
    results = run_jobs(jobs, out / "cache", "faults", workers, scheduler)
    bound = 2.0 * config.adaptive.working_range_counts
    rows = []
    for (method, k), job, result in zip(keys, jobs, results, strict=True):
        for motor in case_motors(cases[k]):
            m = result.metrics[motor - 1]
            e_true = true_error_counts(job.folder, motor, config.plant.counts_per_rad)
            rows.append({"method": method, "fault": case_name(cases[k]), "motor": motor,
                         "pi_index": m["pi_index"], "max_abs_e_counts": m["max_abs_e_counts"],
                         "pi_index_true": pi_index(e_true),
                         "max_abs_e_true_counts": float(np.max(np.abs(e_true))) if len(e_true)
                         else float("nan"),
                         "sliding_fraction": m["sliding_fraction"],
                         "bounded": (not m["diverged"]) and m["max_abs_e_counts"] <= bound,
                         "diverged": m["diverged"]})
    write_csv(out / "faults.csv", rows, COLUMNS)
    lines = [f"| method | fault | motor | PI index, measured / true | max abs e (counts), measured / "
             f"true | sliding % | bounded (|e| ≤ {bound:g}) |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['method']} | {r['fault']} | {r['motor']} | {r['pi_index']:.2f} / "
                     f"{r['pi_index_true']:.2f} | {r['max_abs_e_counts']:.1f} / "
                     f"{r['max_abs_e_true_counts']:.1f} | {100 * r['sliding_fraction']:.1f} | "
                     f"{'yes' if r['bounded'] else 'no'}{' (diverged)' if r['diverged'] else ''} |")
    table = "\n".join(lines) + "\n"
    write_text(out / "faults.md", f"# hdsim faults\n\n{config.sim.duration:g} s per run.\n\n" + table)
    replace_results(out, result_files(jobs, out))
    print(table, end="")
    print(f"wrote {out}")
    return 0

