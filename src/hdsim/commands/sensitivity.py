"""Global sensitivity of the thesis's table to the constants it leaves open (SALib).

    hdsim sensitivity [--space FILE] [--duration S] [--seeds K]
                      [--trajectories R] [--samples N] [--top K]
                      [--workers N] [--scheduler ADDRESS] [--out DIR]

Over the ranges of the calibration's space file (default experiments/configs/calibrate.yaml;
a log range is sampled in log10 of the value): Morris screening of every constant (R
trajectories), then Sobol indices (Saltelli's sampling, N base samples, first and total
order) of the K constants that matter most, the others at their a-priori values. Outputs:
each method's log10 PI index, each network's node count, the inversions of the thesis's
ranking and the calibration's objective. Every point runs every method on short runs
(--duration, default 20 s) on seeds 0..K−1 (of every fit member the space names) through the
batch runner, cached like the study.

Writes under DIR (default results/sensitivity/): morris.csv, sobol.csv, sensitivity.md,
figures/morris.png, figures/sobol.png and cache/.
"""

from __future__ import annotations

from pathlib import Path

from hdsim.cli import (
    Parser,
    add_batch,
    check_batch,
    check_duration,
    main_guard,
    out_lock,
    require_extra,
)
from hdsim.commands.calibrate import DEFAULT_SPACE
from hdsim.study.sensitivity import check_counts, result_files, sensitivity
from hdsim.study.space import read_space


def main(argv: list[str] | None = None) -> int:
    parser = Parser(prog="hdsim sensitivity", description=__doc__)
    parser.add_argument("--space", type=Path, help="search-space YAML (default configs/calibrate.yaml)")
    parser.add_argument("--duration", type=float, default=20.0, help="run length, s (default 20)")
    parser.add_argument("--seeds", type=int, default=1, help="seeds 0..K−1 per point (default 1)")
    parser.add_argument("--trajectories", type=int, default=4, help="Morris trajectories (default 4)")
    parser.add_argument("--samples", type=int, default=8,
                        help="Sobol base samples, a power of 2 (default 8)")
    parser.add_argument("--top", type=int, default=3, help="constants given to Sobol (default 3)")
    add_batch(parser)
    parser.add_argument("--out", type=Path, help="output folder (default results/sensitivity)")

    def body() -> int:
        args = parser.parse_args(argv)
        require_extra("SALib", "study", "the sensitivity analysis")
        space = read_space(args.space or DEFAULT_SPACE)
        check_duration(args)
        check_counts(space, args.seeds, args.trajectories, args.samples, args.top)
        workers, out = check_batch(args, "sensitivity")
        with out_lock(out, "a sensitivity analysis", result_files(out)):
            return sensitivity(space, out, workers, args.scheduler, args.duration, args.seeds,
                               args.trajectories, args.samples, args.top)

    return main_guard(body)

