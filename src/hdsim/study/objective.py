"""The calibration's objective: how far one set of constants puts the simulated table from
the thesis's (PI indices, node counts, ranking), and the runs that score it."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hdsim.config import Config
from hdsim.params import bounded, overlay
from hdsim.study.verdict import verdict
from hdsim.thesis import THESIS

METHODS = tuple(THESIS)                              # the thesis's table, in its ranking order
NETWORKS = tuple(m for m in METHODS if THESIS[m][1] is not None)
# the node counts the objective fits: the three fuzzy networks' (issue 24). Sanner's "N ≈ 220"
# is the middle of a count the thesis saw jump between 180 and 260: reported, not fitted
FITTED_NODES = ("fuzzy-wavelet", "fuzzy-fourier", "fuzzy-rbf")
PI_FLOOR, PI_CEIL = 1e-3, 1e9                        # counts²: a PI index clipped to this for the log


@dataclass(frozen=True)
class ObjectiveWeights:
    node_weight: float = bounded(1.0, lo=0.0, hi=100.0)       # × mean |ln((n_sim+1)/(n_thesis+1))|
    inversion_penalty: float = bounded(0.5, lo=0.0, hi=100.0)  # per pair ranked against the thesis
    diverged_penalty: float = bounded(5.0, lo=0.0, hi=100.0)   # per method with a diverged run
    target_penalty: float = bounded(1.0, lo=0.0, hi=100.0)     # per target of the verdict missed


def method_scores(rows: list[dict]) -> dict[str, dict]:
    """Per method, from the rows of all its runs (evaluate's: both motors, every run): mean
    PI index, mean node count of the last 20 s, mean f̂_p error, whether any run diverged."""
    out = {}
    for method in dict.fromkeys(r["method"] for r in rows):
        mine = [r for r in rows if r["method"] == method]
        out[method] = {"pi_index": float(np.mean([r["pi_index"] for r in mine])),
                       "nodes": float(np.mean([r["avg_nodes_last20s"] for r in mine])),
                       "f_hat_rel_rms": float(np.mean([r["f_hat_rel_rms"] for r in mine])),
                       "diverged": any(r["diverged"] for r in mine)}
    return out


def _clipped(pi: float) -> float:
    return PI_CEIL if not math.isfinite(pi) else min(max(pi, PI_FLOOR), PI_CEIL)


def objective_terms(rows: list[dict], weights: ObjectiveWeights) -> dict:
    """Every term of the objective of one trial, from the rows of all its runs (evaluate's:
    the five methods, every run and motor; ``method_scores`` of them are the scores).

    pi_term = mean over methods of |ln(PI_sim/PI_thesis)|; node_term = mean over the three
    fuzzy networks (FITTED_NODES) of |ln((n_sim + 1)/(n_thesis + 1))| (the +1 keeps an empty
    network finite; Sanner's count and error are in the terms, not in the objective);
    inversions = pairs of methods ranked against the thesis; targets_missed = the targets of
    the compare's verdict (issue 30) judged on these runs and not met, A_d's among them (a run
    leaving A_d moves no other term); objective = pi_term + node_weight·node_term +
    inversion_penalty·inversions + diverged_penalty·diverged + target_penalty·targets_missed."""
    scores = method_scores(rows)
    terms: dict = {}
    for m in METHODS:
        terms[f"pi_{m}"] = scores[m]["pi_index"]
        terms[f"pi_err_{m}"] = abs(math.log(_clipped(scores[m]["pi_index"]) / THESIS[m][0]))
    for m in NETWORKS:
        n = scores[m]["nodes"]
        terms[f"nodes_{m}"] = n
        terms[f"nodes_err_{m}"] = (abs(math.log((n + 1.0) / (THESIS[m][1] + 1.0)))
                                   if math.isfinite(n) else math.log(THESIS[m][1] + 1.0))
    order = sorted(METHODS, key=lambda m: _clipped(scores[m]["pi_index"]))
    rank = {m: i for i, m in enumerate(order)}
    inversions = sum(rank[a] > rank[b] for i, a in enumerate(METHODS) for b in METHODS[i + 1:])
    terms["pi_term"] = float(np.mean([terms[f"pi_err_{m}"] for m in METHODS]))
    terms["node_term"] = float(np.mean([terms[f"nodes_err_{m}"] for m in FITTED_NODES]))
    terms["inversions"] = int(inversions)
    terms["diverged"] = int(sum(scores[m]["diverged"] for m in METHODS))
    terms["ranking"] = " < ".join(order)
    judged = verdict(rows, list(METHODS))
    terms["targets_met"], terms["targets_judged"] = judged["met"], judged["judged"]
    terms["targets_missed"] = judged["judged"] - judged["met"]
    terms["verdict"] = judged["line"]
    terms["objective"] = (terms["pi_term"] + weights.node_weight * terms["node_term"]
                          + weights.inversion_penalty * inversions
                          + weights.diverged_penalty * terms["diverged"]
                          + weights.target_penalty * terms["targets_missed"])
    for m in NETWORKS:
        terms[f"f_hat_rel_rms_{m}"] = scores[m]["f_hat_rel_rms"]
    return terms


TERM_COLUMNS = ("objective", "pi_term", "node_term", "inversions", "diverged", "targets_missed",
                "targets_met", "targets_judged", "ranking",
                *(f"pi_{m}" for m in METHODS), *(f"pi_err_{m}" for m in METHODS),
                *(f"nodes_{m}" for m in NETWORKS), *(f"nodes_err_{m}" for m in NETWORKS),
                *(f"f_hat_rel_rms_{m}" for m in NETWORKS))


# ---- running configurations ---------------------------------------------------------


# Config sections a controller never reads (hdsim.catalog builds it from the others): a job
# gets their defaults, so that runs differing only there are one run in the cache (a Morris
# step in Sanner's threshold reruns Sanner only). tests/test_calibrate.py checks each entry.
UNUSED_SECTIONS = {
    "pi": ("network", "fuzzy", "sanner", "static", "pi_loopshaped", "pid", "openloop"),
    "sanner-wavelet": ("fuzzy", "static", "pi_loopshaped", "pid", "openloop"),
    **{m: ("sanner", "static", "pi_loopshaped", "pid", "openloop")
       for m in ("fuzzy-wavelet", "fuzzy-fourier", "fuzzy-rbf")},
}


def canonical(config: Config, method: str) -> Config:
    """``config`` with the sections ``method`` never reads at their defaults."""
    return dataclasses.replace(config, **{s: type(getattr(config, s))()
                                          for s in UNUSED_SECTIONS[method]})


# A run of a configuration: (friction family member, run seed); member None is the
# configuration's own profile (friction.profile.seed as it is)
RunCase = tuple[int | None, int]


def run_override(member: int | None, seed: int) -> dict:
    """The config override of one run: its seed, and its family member if it has one."""
    override: dict = {"sim": {"seed": seed}}
    if member is not None:
        override["friction"] = {"profile": {"seed": member}}
    return override


def evaluate(configs: list[Config], runs: list[RunCase], out: Path, address: str | None,
             desc: str) -> list[list[dict]]:
    """Every method on each configuration over ``runs``, all runs in one batch (from
    DIR/cache where done): per configuration, a row per method, run and motor (method,
    member, seed, failure and the motor's metrics, the columns the compare's verdict reads;
    ``method_scores`` of them is what the objective scores). The runs write no files of their
    own: what the calibration keeps is their metrics, in the cache."""
    from hdsim.sim.batch import Job, job_key, run_jobs

    cases = [(i, m, run) for i in range(len(configs)) for m in METHODS for run in runs]
    unique: dict[str, Job] = {}                      # one job per distinct run
    keys = []
    for i, m, run in cases:
        job = Job(canonical(overlay(configs[i], run_override(*run)), m), m, out, files=False)
        keys.append(job_key(job))
        unique.setdefault(keys[-1], job)
    results = dict(zip(unique, run_jobs(list(unique.values()), out / "cache", desc, 1, address),
                       strict=True))
    rows: list[list[dict]] = [[] for _ in configs]
    for (i, m, (member, seed)), key in zip(cases, keys, strict=True):
        result = results[key]
        rows[i].extend({**motor, "method": m, "member": member, "seed": seed,
                        "failure": result.failure or ""} for motor in result.metrics)
    return rows


def with_duration(config: Config, duration: float) -> Config:
    return overlay(config, {"sim": {"duration": duration}})


