"""A grid over any config keys × seeds, for every method.

    hdsim sweep --grid FILE.yaml [--duration S] [--workers N]
                [--scheduler ADDRESS] [--out DIR]

FILE.yaml holds ``sweep: {methods, seeds, grid: {dotted.key: [values…]}}`` beside config
sections (see experiments/configs/sweep.yaml); a grid point runs ``seeds`` seeds from its
own sim.seed. Writes DIR/sweep.csv (one row per method,
grid point, seed and motor) and DIR/figures/<metric>_vs_<key>.png (mean over seeds,
motors and the other keys). Resumable like the compare: done runs are not run again.
"""

from __future__ import annotations

from pathlib import Path

from hdsim.cli import (
    Parser,
    add_batch,
    check_batch,
    check_duration_out,
    duration_override,
    main_guard,
    out_lock,
)
from hdsim.sim.simulator import check_runs
from hdsim.study.sweep import plan, read_grid, result_files, sweep


def main(argv: list[str] | None = None) -> int:
    parser = Parser(prog="hdsim sweep", description=__doc__)
    parser.add_argument("--grid", type=Path, required=True, help="YAML file with a sweep section")
    parser.add_argument("--duration", type=float, help="simulated seconds per run")
    add_batch(parser)
    parser.add_argument("--out", type=Path, help="output folder (default results/sweep)")

    def body() -> int:
        args = parser.parse_args(argv)
        check_duration_out(args)
        base, methods, seeds, grid = read_grid(args.grid, sim=duration_override(args))
        workers, out = check_batch(args, "sweep", "cache", "runs", "figures")
        cases, jobs = plan(base, methods, seeds, grid, out)
        check_runs(job.config for job in jobs)
        with out_lock(out, "a sweep", result_files(jobs, grid, out)):
            return sweep(cases, jobs, methods, grid, out, workers, args.scheduler)

    return main_guard(body)

