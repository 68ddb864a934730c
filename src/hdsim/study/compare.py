"""The thesis's comparison (section 6.5) on the simulated robot (the command is ``python -m
experiments.compare``): the compare config read, every method run on the same plant, seeds
and reference through the batch runner, compare.csv, compare.md and config.yaml, each
method's figures and recording as its run comes back, and the tables of the compare:
summary, time course, per member, statistics over runs. A run is one (friction family member,
seed) pair of a method; without ``members`` the compare runs the config's one profile."""

from __future__ import annotations

import dataclasses
import functools
import math
from contextlib import nullcontext
from pathlib import Path

import numpy as np
import yaml

from hdsim.cli import MAX_SEEDS, UsageError, experiment_section, section_methods, section_seeds
from hdsim.config import Config, merged, names_its_file, read_yaml
from hdsim.controllers.python_api import folder_name
from hdsim.friction.profiles import PROFILE_FIELDS, ProfileParams, has_members
from hdsim.params import ConfigError, overlay, short
from hdsim.signals import signalled
from hdsim.sim.batch import Result
from hdsim.sim.metrics import METRIC_NAMES, METRICS
from hdsim.study.verdict import verdict, verdict_json
from hdsim.thesis import THESIS, THESIS_TIME_COURSE

EXTRA_COLUMNS = {   # compare.csv's columns after the metrics: name → meaning (docs' tables)
    "member": "the friction family member of the run's plant (`friction.profile.seed`; "
              "`--members`), the profile's seed also for a profile without members",
    "thesis_pi_index": "the thesis's PI index of the method (6.5), empty for a method it did not run",
    "thesis_avg_nodes": "the thesis's node count of the method (6.5), likewise",
    "failure": "why a run stopped early (it diverged, or its controller raised or returned "
               "nonsense), its scores then left empty; empty for a run that went the distance"}
CSV_COLUMNS = ("method", "seed", "motor", *METRIC_NAMES, *EXTRA_COLUMNS)
TABLE_FILES = ("compare.csv", "compare.md", "verdict.json")   # the table of all its runs
RECORDING = "compare.rrd"


def summary_files() -> list[str]:
    """What a compare writes about all its runs together (its runs' own files aside), inside
    its --out: an earlier compare's are removed before the runs start, so that one stopped
    part-way leaves no table beside runs it does not describe (config.yaml stays: it may be
    the --config given)."""
    from hdsim.viz.figures import COMPARISON_FIGURES, PI_SUMMARY

    return [*TABLE_FILES, RECORDING, *(f"figures/{n}" for n in (*COMPARISON_FIGURES, PI_SUMMARY))]


@names_its_file
def read_compare_config(path: Path, **overrides: dict
                        ) -> tuple[Config, list[str], int, list[int] | None]:
    """The file's config with ``overrides`` (section → mapping) laid over it, methods, seeds
    and the friction family members (None: the config's own profile, the default)."""
    data = read_yaml(path)
    section = experiment_section(data, "compare", {"methods", "seeds", "members"})
    methods = section_methods(section, "compare", list(THESIS))
    seeds = section_seeds(section, "compare")
    members = section.get("members")
    if members is not None:
        if not isinstance(members, list) or not all(type(m) is int for m in members):
            raise ConfigError(f"config key 'compare.members': expected a list of whole numbers, "
                              f"got {short(members)}")
        members = checked_members(members, "config key 'compare.members'")
    return overlay(Config(), merged(data, **overrides)), methods, seeds, members


# a member is a friction.profile.seed: its bound, read from the field's declaration
MEMBER_MAX = int(next(f for f in dataclasses.fields(ProfileParams) if f.name == "seed").metadata["hi"])


def checked_members(members: list[int], what: str) -> list[int]:
    """A list of family members, each once, in [0, MEMBER_MAX], at most MAX_SEEDS of them;
    else an error about ``what`` (``_members_error``)."""
    error = _members_error(what)
    if not members:
        raise error(f"{what}: expected at least one member")
    if len(members) > MAX_SEEDS:
        raise error(f"{what}: {len(members)} members, at most {MAX_SEEDS}")
    bad = [m for m in members if not 0 <= m <= MEMBER_MAX]
    if bad:
        raise error(f"{what}: member {bad[0]} outside [0, {MEMBER_MAX}]")
    twice = sorted({m for m in members if members.count(m) > 1})
    if twice:
        raise error(f"{what}: member {twice[0]} given more than once")
    return members


def parse_members(text: str) -> list[int]:
    """--members: comma-separated members and inclusive ranges, e.g. ``0-7`` or ``0,3,8-9``,
    in ASCII digits (``²`` is a digit to str.isdigit that int() refuses; ``٣`` one it reads)."""
    members = []
    for part in text.split(","):
        lo, dash, hi = part.strip().partition("-")
        if not all(n.isascii() and n.isdigit() for n in ((lo, hi) if dash else (lo,))):
            raise UsageError(f"--members: expected members like 0-7 or 0,3,5, got {text!r}")
        first, last = int(lo), int(hi) if dash else int(lo)
        if last < first:
            raise UsageError(f"--members: range {part.strip()} runs backwards")
        if last - first >= MAX_SEEDS:
            raise UsageError(f"--members: range {part.strip()} has more than {MAX_SEEDS} members")
        members.extend(range(first, last + 1))
    return checked_members(members, "--members")


def _members_error(what: str) -> type[Exception]:
    """A wrong member is a UsageError of the option ``what`` (``--members``), else a
    ConfigError of a config key (which ``naming_file`` then names the file of)."""
    return UsageError if what.startswith("--") else ConfigError


def check_members(config: Config, members: list[int] | None, what: str = "--members") -> None:
    """Members need a profile that has them (one that reads ``friction.profile.seed``)."""
    name = config.friction.profile.name
    if members is not None and not has_members(name):
        having = ", ".join(n for n in PROFILE_FIELDS if has_members(n))
        raise _members_error(what)(f"{what}: friction profile {name!r} has no family members "
                         f"(profiles with members: {having})")


def run_dir(out: Path, method: str, member: int, seed: int, by_member: bool) -> Path:
    """A run's folder: runs/<method>/seed<k>, or runs/<method>/member<j>/seed<k> when the
    compare runs members of the friction family."""
    return (out / "runs" / folder_name(method) / (f"member{member}" if by_member else "")
            / f"seed{seed}")


def table_rows(results: dict[tuple[str, int, int], Result]) -> list[dict]:
    """compare.csv from the results by (method, member, seed): a row per method, member, seed
    and motor (the member in its own column after the metrics); ``failure`` says why a run stopped
    early (it diverged, or its controller failed), empty for a run that went the distance.
    A failed run has no scores (empty; its truncated run's are in its summary.json)."""
    rows = []
    for (method, member, seed), result in results.items():
        for m in result.metrics:
            thesis = THESIS.get(method, (None, None))
            scores = {k.name: "" if result.failure and k.score else m[k.name] for k in METRICS}
            rows.append({"method": method, "seed": seed, "motor": m["motor"], **scores,
                         "member": member, "thesis_pi_index": thesis[0], "thesis_avg_nodes": thesis[1],
                         "failure": result.failure or ""})
    return rows


def _run(row: dict) -> tuple[int, int]:
    """The run a row belongs to: (member, seed)."""
    return row["member"], row["seed"]


def _failed_runs(rows: list[dict], method: str) -> list[tuple[int, int]]:
    return sorted({_run(r) for r in rows if r["method"] == method and r["failure"]})


def _run_name(run: tuple[int, int], by_member: bool) -> str:
    return f"member {run[0]} seed {run[1]}" if by_member else f"seed {run[1]}"


def fmt(v, digits=2) -> str:
    """A table cell: v to ``digits`` decimals, "—" for none or not finite."""
    return "—" if v is None or (isinstance(v, float) and not np.isfinite(v)) else f"{v:.{digits}f}"


def mean(values) -> float:
    """The mean, NaN of nothing."""
    return float(np.mean(values)) if len(values) else float("nan")


def summary_table(rows: list[dict], methods: list[str], by_member: bool = False) -> str:
    """Markdown: per method the mean over its runs ((member, seed) pairs) and motors beside
    the thesis, failed runs left out of the means and counted (named: their seeds, and
    members when ``by_member``); then the failed runs and why."""

    lines = ["| method | PI index, thesis | PI index, sim (motor 1 / 2) | nodes, thesis "
             "| nodes, sim | max abs e (counts) | sliding % | tip error (mm, RMS) | failed runs "
             "| f̂_p rel. RMS |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for method in methods:
        runs = {_run(r) for r in rows if r["method"] == method}
        failed = _failed_runs(rows, method)
        mine = [r for r in rows if r["method"] == method and not r["failure"]]
        pi = [mean([r["pi_index"] for r in mine if r["motor"] == k]) for k in (1, 2)]
        emax = max((r["max_abs_e_counts"] for r in mine), default=float("nan"))
        thesis = THESIS.get(method, (None, None))
        if not failed:
            named = "no"
        elif by_member:
            named = f"{len(failed)} of {len(runs)} ({', '.join(f'{j}/{k}' for j, k in failed)}: member/seed)"
        else:
            named = f"{len(failed)} of {len(runs)} (seed{'s' * (len(failed) > 1)} " \
                    f"{', '.join(str(k) for _, k in failed)})"
        lines.append(f"| {method} | {fmt(thesis[0])} | {fmt(pi[0])} / {fmt(pi[1])} | "
                     f"{fmt(thesis[1], 0)} | {fmt(mean([r['avg_nodes_last20s'] for r in mine]), 1)} | "
                     f"{fmt(emax, 1)} | {fmt(100 * mean([r['sliding_fraction'] for r in mine]), 1)} | "
                     f"{fmt(mean([r['tip_error_mm'] for r in mine]))} | {named} | "
                     f"{fmt(mean([r['f_hat_rel_rms'] for r in mine]))} |")
    failures = {(r["method"], *_run(r)): r["failure"] for r in rows if r["failure"]}
    if failures:
        lines += ["", "Failed runs (left out of every mean, ranked last, in no test):", ""]
        lines += [f"- {m} {_run_name((j, k), by_member)}: {why} "
                  f"({run_dir(Path(), m, j, k, by_member).as_posix()}/summary.json)"
                  for (m, j, k), why in failures.items()]
    return "\n".join(lines) + "\n"


def time_course_table(rows: list[dict], methods: list[str]) -> str:
    """Markdown: the thesis's observations of its robot (6.4) beside the simulated ones, the
    mean over runs and motors of the runs that did not fail (u_a share: "dominant", read
    as more than half)."""

    lines = ["| method | nodes at 45 s | final nodes | node changes, last 60 s | sliding % "
             "| u_a share of u | RMS e (counts) |", "|---|---|---|---|---|---|---|"]
    for method in methods:
        mine = [r for r in rows if r["method"] == method and not r["failure"]]

        def cell(key, scale=1.0, digits=1, mine=mine):
            return fmt(scale * mean([r[key] for r in mine]), digits)

        lines.append(f"| {method} | {cell('nodes_at_45s')} | {cell('final_nodes')} | "
                     f"{cell('node_changes_last60s')} | {cell('sliding_fraction', 100.0)} | "
                     f"{cell('u_a_share', digits=2)} | {cell('rms_e_counts')} |")
    for method, seen in THESIS_TIME_COURSE.items():
        lines.append(f"| thesis, {method} (6.4) | ≈ {seen['nodes_at_45s']:.0f} | {seen['final_nodes']:.0f} | "
                     f"few | {100 * seen['sliding_fraction']:.0f} | > {seen['u_a_share']:.1f} | "
                     f"≈ {seen['rms_e_counts']:.0f} |")
    return "\n".join(lines) + "\n"


def member_table(rows: list[dict], methods: list[str]) -> str:
    """Markdown: per friction family member, each method's PI index and node count (mean over
    the member's seeds and motors, failed runs left out and counted)."""
    members = sorted({r["member"] for r in rows})
    lines = ["| member | " + " | ".join(f"{m}: PI index / nodes / failed" for m in methods) + " |",
             "|---|" + "---|" * len(methods)]
    for j in members:
        cells = []
        for m in methods:
            mine = [r for r in rows if r["method"] == m and r["member"] == j]
            scored = [r for r in mine if not r["failure"]]
            failed = len({r["seed"] for r in mine if r["failure"]})
            cells.append(f"{fmt(mean([r['pi_index'] for r in scored]))} / "
                         f"{fmt(mean([r['avg_nodes_last20s'] for r in scored]), 1)} / {failed}")
        lines.append(f"| {j} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def config_text(config: Config, methods: list[str], seeds: int,
                members: list[int] | None = None) -> str:
    """config.yaml: every value the compare used, a --config for the same compare."""
    section = {"methods": methods, "seeds": seeds, **({"members": members} if members else {})}
    return yaml.safe_dump({"compare": section, **config.as_dict()}, sort_keys=False)


def compare_jobs(config: Config, methods: list[str], seeds: int, out: Path, mode: str,
                 members: list[int] | None) -> tuple[list, list, list[int], list[Path]]:
    """(the runs' jobs, their (method, member, seed) keys, the members, the files the
    compare writes but its figures): what ``compare`` computes and where, known before it
    runs."""
    from hdsim.sim.batch import Job, run_files

    base_seed = config.sim.seed
    by_member = members is not None
    family = members if by_member else [config.friction.profile.seed]
    keys = [(m, j, base_seed + k) for m in methods for j in family for k in range(seeds)]

    def plant(member: int, seed: int) -> Config:
        changes = {"sim": {"seed": seed}}
        if by_member:
            changes["friction"] = {"profile": {"seed": member}}
        return overlay(config, changes)

    jobs = [Job(plant(j, seed), m, run_dir(out, m, j, seed, by_member),
                keep=seed == base_seed and j == family[0]) for m, j, seed in keys]
    made = run_files(jobs) + [out / n for n in (*TABLE_FILES, "config.yaml")]
    if mode != "off":
        made.append(out / RECORDING)
    return jobs, keys, family, made


def compare(config: Config, methods: list[str], seeds: int, out: Path, mode: str,
            url: str | None, workers: int, scheduler: str | None = None,
            constants: Path | None = None, members: list[int] | None = None) -> int:
    """Every method × member × seed (members None: the config's own profile only, the runs
    under runs/<method>/seed<k>), the tables and the verdict over every (member, seed) run."""
    from hdsim.sim.batch import run_jobs
    from hdsim.sim.io import (
        atomic_path,
        disk_summary,
        record_results,
        remove_stale_temporaries,
        replace_results,
        results_record,
        write_csv,
        write_text,
    )
    from hdsim.viz.figures import PI_SUMMARY, comparison_figures, method_figures, pi_summary
    if mode != "off":                # rerun: 0.3 s of imports that --rerun off does not use
        from hdsim.viz.recording import log_run, open_recording

    check_members(config, members)
    base_seed = config.sim.seed
    by_member = members is not None
    jobs, keys, family, made = compare_jobs(config, methods, seeds, out, mode, members)
    figures = out / "figures"

    # each run's figures and recording as it comes back, while the others go on; the
    # recording is written beside compare.rrd and moved onto it once every run is in it, and
    # opened with the first run back (on a cold cache, opening it first would hold the
    # compile up); a killed compare's temporary recording is removed here
    remove_stale_temporaries(out)
    recorded = set(results_record(out)[1])      # a compare's (the lock checked the kind)
    for name in summary_files():
        if name in recorded:
            (out / name).unlink(missing_ok=True)
    with atomic_path(out / RECORDING) if mode != "off" else nullcontext() as rrd:
        recording = functools.cache(lambda: None if mode == "off" else
                                    open_recording(mode, url, rrd, methods, config, "compare"))

        def draw(i, result):
            if jobs[i].keep:
                method = jobs[i].controller
                drawn = method_figures(result.run, method, figures)
                made.extend(drawn)
                record_results(out, drawn)
                if (rec := recording()) is not None:
                    log_run(rec, result.run, method, THESIS.get(method))
            if signalled():       # a Ctrl-C while drawing may have been lost in a finalizer
                raise KeyboardInterrupt

        results = run_jobs(jobs, out / "cache", "compare", workers, scheduler, on_result=draw)
        if (rec := recording()) is not None:
            rec.flush()
            rec.disconnect()      # the file complete before it is moved into place
    by_key = dict(zip(keys, results, strict=True))

    rows = table_rows(by_key)
    write_csv(out / "compare.csv", rows, CSV_COLUMNS)
    table = summary_table(rows, methods, by_member) + "\n" + time_course_table(rows, methods)
    if len(family) > 1:
        table += "\nPer member (mean over its seeds and motors):\n\n" + member_table(rows, methods)
    if len(keys) > len(methods):
        table += "\n" + seed_statistics(rows, methods)
    judged = verdict(rows, methods)
    table += "\n" + judged["line"] + "\n"
    over = f" × members {', '.join(map(str, family))} of the {config.friction.profile.name!r} " \
           "friction family" if by_member else ""
    header = (f"# hdsim compare\n\n{len(methods)} methods × {seeds} seed(s) from seed {base_seed}{over}, "
              f"{config.sim.duration:g} s, both motors. PI index = mean e² in encoder counts "
              f"(eq 52); nodes = mean active nodes of the last 20 s. Constant set: "
              f"{constants or 'as given'}.\n\n")
    write_text(out / "compare.md", header + table)
    write_text(out / "verdict.json", verdict_json(judged))
    write_text(out / "config.yaml", config_text(config, methods, seeds, members))

    first = {m: by_key[(m, family[0], base_seed)].run for m in methods}
    made.extend(comparison_figures(first, figures, THESIS))
    record_results(out, made)
    pi_summary([r for r in rows if not r["failure"]], methods, THESIS, figures / PI_SUMMARY)
    replace_results(out, [*made, figures / PI_SUMMARY])
    print(table, end="")
    print(f"wrote {out}: {disk_summary(out)}; cache/ keeps every run for the next compare "
          "(remove it to free the space)")
    return 0


def _t_quantile(dof: int) -> float:
    """The 97.5 % quantile of Student's t with ``dof`` degrees of freedom."""
    from scipy import stats  # here, not in every worker (which imports this module)

    return float(stats.t.ppf(0.975, dof))


def _paired_p(a: list[float], b: list[float]) -> float:
    """p of the paired t-test of ``a`` against ``b``; NaN below two pairs, as scipy gives it,
    without importing scipy.stats (0.6 s of CPU) for a compare of one seed, the default."""
    if len(a) < 2:
        return math.nan
    from scipy import stats

    return float(stats.ttest_rel(a, b).pvalue)


def seed_statistics(rows: list[dict], methods: list[str]) -> str:
    """Mean and 95 % confidence interval over runs ((member, seed) pairs) of the PI index
    (mean of both motors of a run: they share its arm, so they are one sample), and a paired
    t-test between neighbours in the resulting ranking, paired run by run (same member and
    seed). A method with failed runs ranks below every method without (fewer failures first,
    then by the mean of its other runs), its failed runs in no mean, and its pairs are not
    tested."""
    per_seed = {m: {} for m in methods}
    for r in rows:
        if not r["failure"]:
            per_seed[r["method"]].setdefault(_run(r), []).append(r["pi_index"])
    per_run = {m: {run: float(np.mean(v)) for run, v in d.items()} for m, d in per_seed.items()}
    samples = {m: np.array([v for _, v in sorted(d.items())]) for m, d in per_run.items()}
    failed = {m: len(_failed_runs(rows, m)) for m in methods}

    def order(m: str) -> tuple:
        return failed[m], float(np.mean(samples[m])) if len(samples[m]) else math.inf

    lines = ["| rank | method | PI index, mean over runs | 95 % CI (t) | runs | failed |",
             "|---|---|---|---|---|---|"]
    ranked = sorted(methods, key=order)
    for rank, m in enumerate(ranked, 1):
        x = samples[m]
        mean = f"{np.mean(x):.2f}" if len(x) else "—"
        half = (f"± {_t_quantile(len(x) - 1) * np.std(x, ddof=1) / np.sqrt(len(x)):.2f}"
                if len(x) > 1 else "—")
        lines.append(f"| {rank} | {m} | {mean} | {half} | {len(x)} | {failed[m]} |")
    lines += ["", "| pair (better < worse) | paired t-test across runs, p | differ at 5 %? |",
              "|---|---|---|"]
    for a, b in zip(ranked, ranked[1:], strict=False):
        if failed[a] or failed[b]:
            lines.append(f"| {a} < {b} | — (failed runs: not tested) | — |")
            continue
        both = sorted(per_run[a].keys() & per_run[b].keys())
        p = _paired_p([per_run[a][k] for k in both], [per_run[b][k] for k in both])
        lines.append(f"| {a} < {b} | {p:.3g} | {'yes' if p < 0.05 else 'no'} |")
    return "\n".join(lines) + "\n"

