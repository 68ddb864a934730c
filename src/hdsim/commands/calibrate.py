"""Calibration of the constants the thesis leaves open, shared by every method.

    hdsim calibrate [--space FILE] [--trials N] [--seeds K] [--duration S]
                    [--workers N] [--scheduler ADDRESS] [--out DIR] [--timeout S]
                    [--best-only]

An Optuna study (TPE sampler, successive-halving pruner) over the constants of the space
file (default experiments/configs/calibrate.yaml). A trial runs every method of the
thesis's table on the same constants through hdsim's batch runner on dask.distributed,
first short and on one seed (of every fit member of the friction family, if the space names
members), at full length and on all K fit seeds (0..K−1) only if it is among the best third of
its rung, both of every trial so far and of its batch of nine.
Its objective: mean |ln(PI_sim/PI_thesis)| over the five methods + a node-count term over
the three fuzzy networks + a penalty per inversion of the thesis's ranking, per method with
a diverged run and per target of the compare's verdict missed. The best set is then run on
the held-out members, seeds and random friction profiles the fit never saw, beside the
a-priori set (and the trial whose ranking came nearest the thesis's, if it is another), each
case with the compare's verdict.

Writes under DIR (default results/calibrate/): study.log (Optuna's journal: a second call
with a larger --trials continues it; Ctrl-C keeps every finished trial), trials.csv,
best.yaml, validation.csv, validation.md and cache/ (every run, by configuration and code).
"""

from __future__ import annotations

from pathlib import Path

from hdsim.cli import (
    Parser,
    UsageError,
    add_batch,
    check_batch,
    check_count,
    check_duration,
    given,
    main_guard,
    out_lock,
    require_extra,
)
from hdsim.commands import CONFIGS
from hdsim.study.calibrate import MAX_TRIALS, calibrate, check_journal, check_runs, result_files
from hdsim.study.space import read_space

DEFAULT_SPACE = CONFIGS / "calibrate.yaml"


def main(argv: list[str] | None = None) -> int:
    parser = Parser(prog="hdsim calibrate", description=__doc__)
    parser.add_argument("--space", type=Path, help="search-space YAML (default configs/calibrate.yaml)")
    parser.add_argument("--trials", type=int, default=100, help="finished trials the study should have")
    parser.add_argument("--seeds", type=int, help="fit seeds 0..K−1 at full fidelity (default: the space's)")
    parser.add_argument("--duration", type=float, help="full run length, s (default 120)")
    add_batch(parser)
    parser.add_argument("--out", type=Path, help="output folder (default results/calibrate)")
    parser.add_argument("--timeout", type=float,
                        help="start no new trials after this many seconds (default: none)")
    parser.add_argument("--best-only", action="store_true",
                        help="validate without the a-priori set beside the best (and nearest-ranking) one")

    def body() -> int:
        args = parser.parse_args(argv)
        require_extra("optuna", "study", "the calibration")
        check_duration(args)
        space = read_space(args.space or DEFAULT_SPACE, args.seeds, args.duration)
        check_count(args, "trials", 1, MAX_TRIALS)
        if args.timeout is not None and not args.timeout > 0:
            raise UsageError(f"--timeout: expected seconds > 0, got {given(args, 'timeout')}")
        workers, out = check_batch(args, "calibrate", "cache")
        check_runs(space)
        check_journal(out / "study.log")
        with out_lock(out, "a calibrate", result_files(out)):
            return calibrate(space, args.trials, out, workers, args.scheduler, args.timeout,
                             not args.best_only)

    return main_guard(body)

