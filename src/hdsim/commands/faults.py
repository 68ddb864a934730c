"""Every method under every fault of experiments/configs/faults.yaml.

    hdsim faults [--config FILE] [--duration S] [--methods A,B,…]
                 [--workers N] [--scheduler ADDRESS] [--out DIR]

Each entry of ``experiment.faults`` is one fault or a list of faults combined in one run.
Prints, per method, fault and motor hit, the PI index (eq 52, counts²) and largest |e| of
the measured error (encoder reading − reference, what the controller sees) and of the true
one (true motor angle in counts − reference: what a glitch or a dropout hides), the share
of samples under the sliding guard, and whether the state stayed bounded (measured |e|
within twice A_d, no divergence). Writes faults.csv and faults.md under DIR
(default results/faults/) and each run's files under DIR/runs/.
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
    parse_methods,
)
from hdsim.commands import CONFIGS
from hdsim.sim.simulator import check_runs
from hdsim.study.faults import plan, read_config, result_files, run

DEFAULT_CONFIG = CONFIGS / "faults.yaml"


def main(argv: list[str] | None = None) -> int:
    parser = Parser(prog="hdsim faults", description=__doc__)
    parser.add_argument("--config", type=Path, help="YAML file (default configs/faults.yaml)")
    parser.add_argument("--duration", type=float, help="simulated seconds (default 20)")
    parser.add_argument("--methods", help="comma-separated controller names")
    add_batch(parser)
    parser.add_argument("--out", type=Path, help="output folder")

    def body() -> int:
        args = parser.parse_args(argv)
        check_duration_out(args)
        config, methods, faults = read_config(args.config or DEFAULT_CONFIG, sim=duration_override(args))
        if args.methods is not None:
            methods = parse_methods(args.methods)
        workers, out = check_batch(args, "faults", "cache", "runs")
        check_runs([config])
        with out_lock(out, "a faults experiment", result_files(plan(config, methods, faults, out)[1], out)):
            return run(config, methods, faults, out, workers, args.scheduler)

    return main_guard(body)

