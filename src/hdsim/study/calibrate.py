"""The calibration of the constants the thesis leaves open (issue 13; the command is
``python -m experiments.calibrate``): an Optuna study over the constants of a space file
(hdsim.study.space) that scores every trial with hdsim.study.objective, rung by rung, then
the held-out validation of the best set. Optuna is imported where used: the study extra."""

from __future__ import annotations

import json
import math
import os
import stat
import time
import warnings
from pathlib import Path

import yaml

from hdsim.cli import UsageError
from hdsim.config import Config
from hdsim.friction.profiles import PROFILE_FIELDS, ProfileParams
from hdsim.params import overlay, short, to_dict
from hdsim.sim.batch import cluster
from hdsim.study.objective import (
    METHODS,
    NETWORKS,
    TERM_COLUMNS,
    RunCase,
    evaluate,
    objective_terms,
    with_duration,
)
from hdsim.study.space import Space
from hdsim.study.sweep import nested
from hdsim.thesis import THESIS

STUDY_NAME = "calibrate"
VERDICT_COLUMNS = ("verdict",)        # validation.csv, after the terms: the verdict's line


def check_runs(space: Space) -> None:
    """Every configuration the study and its validation run, at the a-priori constants: one
    refused there (a fidelity shorter than a control step) is refused before study.log is
    made, which would hold this space's study and refuse the next, corrected call's."""
    prior = space.config({c.key: c.prior for c in space.constants})
    for duration, _ in space.rungs:
        full = with_duration(prior, duration)
    for _, override, _ in validation_cases(space):
        overlay(full, override)


# ---- the study ----------------------------------------------------------------------


def open_study(space: Space, out: Path):
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    out.mkdir(parents=True, exist_ok=True)
    journal = out / "study.log"
    check_journal(journal)
    pruner = optuna.pruners.SuccessiveHalvingPruner(
        min_resource=1, reduction_factor=space.study.reduction_factor, min_early_stopping_rate=0)
    try:
        storage = JournalStorage(JournalFileBackend(str(journal)))
        study = optuna.create_study(study_name=STUDY_NAME, storage=storage, pruner=pruner,
                                    direction="minimize", load_if_exists=True)
    except Exception as exc:                 # lines of JSON that do not replay as a study
        raise UsageError(f"--out: {journal} is damaged ({type(exc).__name__}: {short(str(exc), 60)}); "
                         f"{_WAY_ON.format(cache=out / 'cache')}") from None
    # seeded by the trials so far too: a continued study draws new constants, not the first again
    study.sampler = optuna.samplers.TPESampler(
        seed=space.study.sampler_seed + len(study.get_trials(deepcopy=False)), multivariate=True,
        n_startup_trials=space.study.startup_trials)
    stored = study.user_attrs.get("space")
    if stored is None:
        study.set_user_attr("space", space.fingerprint())
        study.enqueue_trial({c.key: c.prior for c in space.constants})   # trial 0: the a-priori set
    elif stored != space.fingerprint():
        raise UsageError(f"--out: {out} holds a study of another space, fidelity, objective or "
                         f"hdsim code; give another --out")
    return study


MAX_JOURNAL_BYTES = 256 * 2**20     # study.log: about 2 MB per 100 trials
MAX_TRIALS = 10_000                 # --trials: a journal of about 200 MB
_WAY_ON = ("move it away to start the study afresh: the runs in {cache} are kept and not computed "
           "again")


def check_journal(path: Path) -> None:
    """study.log, if there is one, is Optuna's journal whole: every line a JSON object ending
    in a newline (a killed write leaves a partial last line, after which the next one is
    appended). Else a UsageError naming the first bad line and the way on. A symlink (Optuna
    would append through it) or anything but a regular file is refused."""
    if not os.path.lexists(path):
        return
    mode = os.lstat(path).st_mode
    if not stat.S_ISREG(mode):
        what = "a symbolic link, which hdsim does not write through" if stat.S_ISLNK(mode) \
            else "not a regular file"
        raise UsageError(f"--out: {path} is {what}; remove it or choose another --out")
    if path.stat().st_size > MAX_JOURNAL_BYTES:
        raise UsageError(f"--out: {path} is larger than {MAX_JOURNAL_BYTES // 2**20} MB; "
                         f"{_WAY_ON.format(cache=path.parent / 'cache')}")
    with path.open("rb") as f:
        for number, line in enumerate(f, start=1):
            try:
                whole = line.endswith(b"\n") and isinstance(json.loads(line), dict)
            except ValueError:               # not UTF-8, not JSON
                whole = False
            if not whole:
                raise UsageError(f"--out: {path} is damaged at line {number}; delete that line and "
                                 f"those after it to keep the trials before, or "
                                 f"{_WAY_ON.format(cache=path.parent / 'cache')}")


def _distributions(space: Space) -> dict:
    from optuna.distributions import FloatDistribution

    return {c.key: FloatDistribution(c.low, c.high, log=c.log, step=c.step)
            for c in space.constants}


def _requeue_unfinished(study) -> None:
    """Trials a stopped call left RUNNING or FAIL are run again with the same constants (their
    finished runs come from the cache) unless the same constants are already queued or done."""
    from optuna.trial import TrialState

    trials = study.get_trials(deepcopy=False)
    for t in trials:
        if t.state == TrialState.RUNNING:
            study.tell(t.number, state=TrialState.FAIL)
    trials = study.get_trials(deepcopy=False)
    kept = [t.params or t.system_attrs.get("fixed_params", {}) for t in trials
            if t.state != TrialState.FAIL]
    for t in trials:
        if t.state == TrialState.FAIL and t.params and t.params not in kept:
            study.enqueue_trial(t.params)
            kept.append(t.params)


def finished(study) -> list:
    from optuna.trial import TrialState

    return [t for t in study.get_trials(deepcopy=False)
            if t.state in (TrialState.COMPLETE, TrialState.PRUNED)]


def run_study(space: Space, trials: int, out: Path, address: str | None, batch: int,
              timeout: float | None = None) -> None:
    """Continue the study in DIR until it has ``trials`` finished (complete or pruned) trials;
    no new batch starts after ``timeout`` seconds.

    Trials are asked in batches of at least ``batch`` (so that every worker has runs) and at
    least one bracket of successive halving, rf^(rungs − 1). A trial goes up a rung only if
    Optuna's pruner keeps it (the best 1/rf of every trial that reached the rung) and it is
    among the best ⌊n/rf⌋ (at least one) of the n of its batch at that rung: the budget the
    fidelities were laid out for. The pruner alone promotes more as TPE improves (a new trial
    is more often among the best so far): 16 of the first 40 trials ran at full fidelity
    (docs/PERFORMANCE.md). The a-priori set (trial 0, or the trial that re-runs it after an
    interruption) always runs at full fidelity: it is what the best set is compared with. A
    last batch smaller than a bracket still sends its best trial up if the pruner keeps it."""
    from optuna.trial import TrialState

    study = open_study(space, out)
    _requeue_unfinished(study)
    distributions = _distributions(space)
    rungs = space.rungs
    rf = space.study.reduction_factor
    batch = max(batch, rf ** (len(rungs) - 1))
    prior = {c.key: c.prior for c in space.constants}   # trial 0's, or its re-run's
    stop = math.inf if timeout is None else time.monotonic() + timeout
    while len(finished(study)) < trials:
        if time.monotonic() > stop:
            print(f"--timeout: stopped at {len(finished(study))} finished trials; the same command "
                  f"continues the study", flush=True)
            break
        alive = [study.ask(distributions) for _ in range(min(batch, trials - len(finished(study))))]
        open_trials = list(alive)
        try:
            for r, (duration, seeds) in enumerate(rungs):
                configs = [with_duration(space.config(t.params), duration) for t in alive]
                label = f"trials {', '.join(str(t.number) for t in alive)}: {duration:g} s × {seeds} seed(s)"
                rows = evaluate(configs, space.fit_runs(seeds), out, address, label)
                kept = []
                for t, trial_runs in zip(alive, rows, strict=True):
                    terms = objective_terms(trial_runs, space.weights)
                    t.set_user_attr("terms", terms)
                    t.set_user_attr("fidelity", [r, duration, seeds])
                    if r == len(rungs) - 1:
                        study.tell(t, terms["objective"])
                        open_trials.remove(t)
                        print(f"trial {t.number}: {_verdict(terms)} at full fidelity", flush=True)
                        continue
                    t.report(terms["objective"], step=rf**r)
                    kept.append((t.should_prune(), terms["objective"], t, terms))
                apriori = [t for _, _, t, _ in kept if t.params == prior]
                kept = [k for k in kept if k[2].params != prior]
                in_bracket = max(1, len(kept) // rf)
                ranked = sorted(kept, key=lambda k: (k[0], k[1]))       # the pruner's keeps first
                alive = apriori + [t for pruned, _, t, _ in ranked[:in_bracket] if not pruned]
                for pruned, _, t, terms in ranked:
                    if t not in alive:
                        study.tell(t, state=TrialState.PRUNED)
                        open_trials.remove(t)
                        why = "pruned" if pruned else "pruned (not in the best of its batch)"
                        print(f"trial {t.number}: {_verdict(terms)} at {duration:g} s × {seeds}: {why}",
                              flush=True)
                if not alive:
                    break
        except KeyboardInterrupt:
            for t in open_trials:
                study.tell(t, state=TrialState.FAIL)
            write_trials(study, space, out)
            raise
        write_trials(study, space, out)
    write_trials(study, space, out)


def _verdict(terms: dict) -> str:
    return (f"objective {terms['objective']:.3f} (PI {terms['pi_term']:.3f}, nodes "
            f"{terms['node_term']:.3f}, {terms['inversions']} inversions, {terms['diverged']} "
            f"diverged, {terms['targets_missed']} of {terms['targets_judged']} targets missed; "
            f"{terms['ranking']})")


def trial_rows(study, space: Space) -> list[dict]:
    rows = []
    for t in study.get_trials(deepcopy=False):
        terms = t.user_attrs.get("terms", {})
        fidelity = t.user_attrs.get("fidelity", [None, None, None])
        row = {"trial": t.number, "state": t.state.name, "rung": fidelity[0],
               "duration_s": fidelity[1], "seeds": fidelity[2],
               **{k: terms.get(k) for k in TERM_COLUMNS},
               **{c.key: t.params.get(c.key) for c in space.constants}}
        rows.append(row)
    return rows


def best_trial(study):
    from optuna.trial import TrialState

    done = [t for t in study.get_trials(deepcopy=False) if t.state == TrialState.COMPLETE]
    return min(done, key=lambda t: (t.value, t.number)) if done else None


def nearest_ranking_trial(study):
    """The finished trial whose ranking came nearest the thesis's at whatever fidelity it
    reached (fewest inversions, then objective): the objective weighs the PI indices' size
    too, so it need not be the best; the validation runs it in full as well."""
    return min(finished(study), key=lambda t: (t.user_attrs["terms"]["inversions"],
                                               t.user_attrs["terms"]["objective"], t.number))


def constants_yaml(space: Space, params: dict[str, float], note: str) -> str:
    """A config file (usable with --config of the compare) of the base plus ``params``."""
    data: dict = {"compare": {"methods": list(METHODS), "seeds": 1}}
    _merge(data, json.loads(json.dumps(space.overrides)))
    _merge(data, {"sim": {"duration": space.study.duration, "seed": 0}})
    for key, value in params.items():
        _merge(data, nested(key, float(value)))
    overlay(Config(), {k: v for k, v in data.items() if k != "compare"})   # checked before written
    header = "".join(f"# {line}\n" for line in note.splitlines())
    return header + yaml.safe_dump(data, sort_keys=False)


def _merge(into: dict, new: dict) -> None:
    for k, v in new.items():
        if isinstance(v, dict) and isinstance(into.get(k), dict):
            _merge(into[k], v)
        else:
            into[k] = v


def write_trials(study, space: Space, out: Path) -> None:
    """trials.csv (every trial, every term) and best.yaml (the best complete trial)."""
    from hdsim.sim.io import write_csv, write_text

    columns = ["trial", "state", "rung", "duration_s", "seeds", *TERM_COLUMNS,
               *(c.key for c in space.constants)]
    write_csv(out / "trials.csv", trial_rows(study, space), columns)
    best = best_trial(study)
    if best is None:
        return
    terms = best.user_attrs["terms"]
    note = (f"Best trial {best.number} of the study in this folder: objective {best.value:.4f} on "
            f"{fit_name(space)}, {space.study.duration:g} s\n"
            f"(PI term {terms['pi_term']:.4f}, node term {terms['node_term']:.4f}, "
            f"{terms['inversions']} inversions, {terms['diverged']} diverged, "
            f"{terms['targets_missed']} of {terms['targets_judged']} targets missed).\n"
            f"Ranking: {terms['ranking']}.")
    write_text(out / "best.yaml", constants_yaml(space, best.params, note))


# ---- held-out validation ------------------------------------------------------------


def fit_name(space: Space) -> str:
    """The fit's runs in words: its seeds, and its members if it has them."""
    seeds = f"seeds {_seeds(list(range(space.study.seeds)))}"
    members = space.study.members
    return f"members {_seeds(list(members))} × {seeds}" if members else seeds


def validation_cases(space: Space) -> list[tuple[str, dict, list[RunCase]]]:
    """(name, config override, runs): the fit, the held-out seeds (on the fit's members), the
    held-out members, each random profile."""
    v = space.validation
    fit_members = space.study.members or (None,)
    cases = [(f"fit ({fit_name(space)})", {}, space.fit_runs(space.study.seeds))]
    if v.seeds:
        cases.append((f"held-out seeds {_seeds(list(v.seeds))}", {},
                      [(m, s) for s in v.seeds for m in fit_members]))
    if v.members:
        cases.append((f"held-out members {_seeds(list(v.members))} × seeds "
                      f"{_seeds(list(v.member_seeds))}", {},
                      [(m, s) for s in v.member_seeds for m in v.members]))
    # the fit's mean level kept; what "random" does not read (the ripple, a constant of the
    # space, say) back at its default, as a profile must have it
    unread = {k: v for k, v in to_dict(ProfileParams()).items() if k not in PROFILE_FIELDS["random"]}
    for p in v.profiles:
        cases.append((f"random profile {p} (seeds {_seeds(list(v.profile_seeds))})",
                      {"friction": {"profile": {**unread, "name": "random", "seed": p}}},
                      [(None, s) for s in v.profile_seeds]))
    return cases


def _seeds(seeds: list[int]) -> str:
    if len(seeds) > 2 and seeds == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}–{seeds[-1]}"
    return ", ".join(map(str, seeds))


def validate(space: Space, sets: dict[str, dict[str, float]], out: Path,
             address: str | None) -> list[dict]:
    """Each constant set on every validation case at full length: rows of validation.csv,
    each with the objective's terms and the compare's verdict over the case's runs (issue 30's
    targets met, of those judged, and the verdict's line)."""
    jobs: list[tuple[str, str, Config, list[RunCase]]] = []
    for set_name, params in sets.items():
        config = with_duration(space.config(params), space.study.duration)
        for case, override, runs in validation_cases(space):
            jobs.append((set_name, case, overlay(config, override), runs))
    by_runs: dict[tuple[RunCase, ...], list[int]] = {}
    for i, (_, _, _, runs) in enumerate(jobs):
        by_runs.setdefault(tuple(runs), []).append(i)
    run_rows: list[list[dict]] = [[] for _ in jobs]
    for runs, idx in by_runs.items():
        got = evaluate([jobs[i][2] for i in idx], list(runs), out, address,
                       f"validation, {len(runs)} run(s) a method")
        for i, r in zip(idx, got, strict=True):
            run_rows[i] = r
    rows = []
    for (set_name, case, _, _), r in zip(jobs, run_rows, strict=True):
        terms = objective_terms(r, space.weights)
        rows.append({"set": set_name, "case": case, **{k: terms[k] for k in TERM_COLUMNS},
                     "verdict": terms["verdict"]})
    return rows


def validation_table(rows: list[dict]) -> str:
    """Markdown: per constant set, methods × cases (PI index / nodes), then the ranking terms."""
    cases = list(dict.fromkeys(r["case"] for r in rows))
    lines = []
    for set_name in dict.fromkeys(r["set"] for r in rows):
        mine = {r["case"]: r for r in rows if r["set"] == set_name}
        lines += [f"### {set_name}", "",
                  "| method | thesis | " + " | ".join(cases) + " |",
                  "|---|---|" + "---|" * len(cases)]
        for m in METHODS:
            pi, nodes = THESIS[m]
            cells = []
            for c in cases:
                r = mine[c]
                cell = f"{r[f'pi_{m}']:.1f}"
                if m in NETWORKS:
                    cell += f" / {r[f'nodes_{m}']:.1f}"
                cells.append(cell)
            lines.append(f"| {m} | {pi:g}{'' if nodes is None else f' / {nodes:g}'} | "
                         + " | ".join(cells) + " |")
        for key, fmt in (("inversions", "{}"), ("diverged", "{}"), ("pi_term", "{:.3f}"),
                         ("node_term", "{:.3f}"), ("objective", "{:.3f}")):
            lines.append(f"| {key} | {'0' if key in ('inversions', 'diverged') else '—'} | "
                         + " | ".join(fmt.format(mine[c][key]) for c in cases) + " |")
        lines.append("| thesis's ranking? | yes | " + " | ".join(
            "yes" if mine[c]["inversions"] == 0 else "no" for c in cases) + " |")
        lines.append("| issue 30's targets met | all | " + " | ".join(
            f"{mine[c]['targets_met']} of {mine[c]['targets_judged']}" for c in cases) + " |")
        lines += ["", *(f"- {c}: {mine[c]['verdict']}" for c in cases), ""]
    return "\n".join(lines)


def write_validation(space: Space, study, out: Path, address: str | None,
                     with_prior: bool = True) -> str | None:
    from hdsim.sim.io import write_csv, write_text

    best = best_trial(study)
    if best is None:
        return None
    sets = {"a-priori": {c.key: c.prior for c in space.constants}} if with_prior else {}
    sets[f"best (trial {best.number})"] = best.params
    nearest = nearest_ranking_trial(study)
    if nearest.params not in sets.values() and nearest.params != best.params:
        duration, seeds = nearest.user_attrs["fidelity"][1:]
        sets[f"fewest inversions (trial {nearest.number}, {nearest.user_attrs['terms']['inversions']} "
             f"at {duration:g} s × {seeds})"] = nearest.params
    rows = validate(space, sets, out, address)
    write_csv(out / "validation.csv", rows, ["set", "case", *TERM_COLUMNS, *VERDICT_COLUMNS])
    constants = "\n".join(f"| {c.key} | [{c.low:g}, {c.high:g}]{' log' if c.log else ''} | "
                          + " | ".join(f"{p[c.key]:.4g}" for p in sets.values()) + " |"
                          for c in space.constants)
    text = (f"# Calibration: validation\n\n{len(finished(study))} finished trials; best trial "
            f"{best.number}, objective {best.value:.4f}. Every case at {space.study.duration:g} s, "
            f"both motors; a cell is PI index / nodes (mean over seeds and motors).\n\n"
            f"| constant | range | {' | '.join(sets)} |\n|---|---|{'---|' * len(sets)}\n{constants}\n\n"
            + validation_table(rows))
    write_text(out / "validation.md", text)
    return text


def result_files(out: Path) -> list[Path]:
    """The files a calibration writes under ``out`` (its cache/ aside) but its journal,
    study.log, which it continues: ``check_journal`` and the space the study records
    (``open_study``) refuse one that is not a calibration's of this space."""
    return [out / n for n in ("trials.csv", "best.yaml", "validation.csv", "validation.md")]


def calibrate(space: Space, trials: int, out: Path, workers: int, scheduler: str | None,
              timeout: float | None, with_prior: bool) -> int:
    """The study in ``out`` continued to ``trials`` finished trials, then its validation
    (beside the a-priori set if ``with_prior``), on a cluster of ``workers`` or ``scheduler``."""
    with cluster(workers, scheduler) as address:
        # two trials per worker: a rung's runs keep every worker busy even after pruning
        batch = 2 * (_cluster_size(address) if scheduler else workers)
        run_study(space, trials, out, address, batch, timeout)
        study = open_study(space, out)
        text = write_validation(space, study, out, address, with_prior)
    print(text or "no trial completed at full fidelity: no best.yaml, no validation")
    print(f"wrote {out}")
    return 0


def _cluster_size(address: str) -> int:
    from distributed import Client

    with Client(address) as client:
        return max(1, sum(client.nthreads().values()))

