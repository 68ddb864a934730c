"""The methods beyond the thesis against the thesis's fuzzy-wavelet (docs/MODEL.md, "Beyond the
thesis").

    hdsim beyond [--config FILE] [--duration S] [--seeds K] [--workers N]
                 [--scheduler ADDRESS] [--out DIR]

Each case of experiments/configs/beyond.yaml is a plant (config overrides) and a list of
methods; every method runs on seeds base…base+K−1, both motors. Prints per case and method
the PI index (eq 52; per seed the mean of both motors) with its 95 % confidence interval
over seeds, the paired difference to fuzzy-wavelet on the same seeds (of the case itself or
of the case named by ``against``) with its 95 % interval and the paired t-test's p, and the
mean active nodes of the last 20 s. Writes beyond.csv and beyond.md under DIR (default
results/beyond/); runs are cached under DIR/cache like the compare's.
"""

from __future__ import annotations

from pathlib import Path

from hdsim.cli import (
    MAX_SEEDS,
    Parser,
    UsageError,
    add_batch,
    check_batch,
    check_count,
    check_duration_out,
    duration_override,
    main_guard,
    out_lock,
)
from hdsim.commands import CONFIGS
from hdsim.sim.simulator import check_runs
from hdsim.study.beyond import beyond, plan, read_beyond_config, result_files

DEFAULT_CONFIG = CONFIGS / "beyond.yaml"


def main(argv: list[str] | None = None) -> int:
    parser = Parser(prog="hdsim beyond", description=__doc__)
    parser.add_argument("--config", type=Path, help="YAML file (default configs/beyond.yaml)")
    parser.add_argument("--duration", type=float, help="simulated seconds per run")
    parser.add_argument("--seeds", type=int, help="seeds per method (default from the config)")
    add_batch(parser)
    parser.add_argument("--out", type=Path, help="output folder (default results/beyond)")

    def body() -> int:
        args = parser.parse_args(argv)
        check_duration_out(args)
        cases, seeds, _ = read_beyond_config(args.config or DEFAULT_CONFIG, sim=duration_override(args))
        if args.seeds is not None:
            seeds = check_count(args, "seeds", 2, MAX_SEEDS)
        if seeds < 2:
            raise UsageError("beyond.seeds: intervals and paired tests need at least 2 seeds")
        workers, out = check_batch(args, "beyond", "cache", "runs")
        check_runs(c.config for c in cases)
        with out_lock(out, "a beyond experiment", result_files(plan(cases, seeds, out)[1], out)):
            return beyond(cases, seeds, out, workers, args.scheduler)

    return main_guard(body)

