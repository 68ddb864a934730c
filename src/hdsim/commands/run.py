"""One run of a controller on both motors.

    hdsim run --controller NAME [--seed K] [--config FILE] [--duration S] [--out DIR]
              [--rerun off|save|spawn|connect[=URL]]

Simulates the controller and prints each motor's PI index (eq 52), node count, largest |e|
and sliding share; writes timeseries.parquet, events.parquet, summary.json, config.yaml and
run.rrd under DIR (default results/run/<controller>/seed<k>/). Exit code 1 if the run
diverged.
"""

from __future__ import annotations

import sys
from pathlib import Path

from hdsim import signals
from hdsim.catalog import CONTROLLERS, check_controller
from hdsim.cli import (
    Parser,
    UsageError,
    add_common,
    check_common,
    check_kept,
    check_writable,
    given,
    main_guard,
    out_lock,
)
from hdsim.config import load_config
from hdsim.controllers.python_api import folder_name


def main(argv: list[str] | None = None) -> int:
    parser = Parser(prog="hdsim run", description=__doc__)
    parser.add_argument("--controller", required=True,
                        help=f"one of {', '.join(CONTROLLERS.names())}, an entry point of "
                        "hdsim.controllers, path/to/file.py:ClassName or package.module:ClassName")
    parser.add_argument("--seed", type=int, default=None, help="seed of the run's Generator")
    add_common(parser)

    def body() -> int:
        args = parser.parse_args(argv)
        check_controller(args.controller)
        mode, url = check_common(args)
        if args.seed is not None and args.seed < 0:
            raise UsageError(f"--seed: expected a whole number >= 0, got {given(args, 'seed')}")
        sim = {k: v for k, v in (("duration", args.duration), ("seed", args.seed)) if v is not None}
        config = load_config(args.config, sim=sim)
        out = args.out or Path("results") / "run" / folder_name(args.controller) / f"seed{config.sim.seed}"

        from hdsim.sim.io import (
            config_yaml,
            remove_stale_temporaries,
            replace_results,
            write_run,
        )
        from hdsim.sim.metrics import motor_metrics
        from hdsim.sim.simulator import check_runs, simulate
        from hdsim.thesis import THESIS

        check_writable(out)
        check_kept(args.config, out / "config.yaml", config_yaml(config))
        check_runs([config])
        files = [out / n for n in ("timeseries.parquet", "events.parquet", "summary.json",
                                   "config.yaml")] + ([out / "run.rrd"] if mode != "off" else [])
        with out_lock(out, "an hdsim run", files):
            remove_stale_temporaries(out)         # of a run that was killed while writing
            title = f"run {args.controller} seed {config.sim.seed}"
            logger = None
            if mode != "off":                     # rerun imported only for a recording
                from hdsim.viz.recording import RunLogger, open_recording

                rec = open_recording(mode, url, out / "run.rrd", [args.controller], config, title)
                logger = rec and RunLogger(rec, args.controller, THESIS.get(args.controller))
            live = logger.update if logger and mode in ("spawn", "connect") else None  # stream as it runs
            print(f"simulating {args.controller} for {config.sim.duration:g} s (Ctrl-C stops it and "
                  "keeps what was simulated)", file=sys.stderr, flush=True)
            with signals.stop_on_signals() as stop:
                result = simulate(config, args.controller, stop, on_chunk=live)
            with signals.keeping():              # after a signal too: the watchdog waits for it
                write_run(result, out)
                replace_results(out, files)
                if logger:
                    logger.update(result)
            for motor in (1, 2):
                m = motor_metrics(result, motor)
                print(f"motor {motor}: PI index {m['pi_index']:.2f} counts², "
                      f"nodes (last 20 s) {m['avg_nodes_last20s']:.1f}, max |e| "
                      f"{m['max_abs_e_counts']:.1f} counts, sliding {100 * m['sliding_fraction']:.1f} %")
            print(f"tip: {m['tip_error_mm']:.3f} mm RMS from the reference's tip")
            if result.diverged:
                print(f"diverged: {result.diverged}")
            if result.interrupted:
                print(f"interrupted at t = {result.duration:.3f} s: wrote what was simulated to {out}",
                      flush=True)
                signals.said()
                return signals.EXIT_INTERRUPTED
            print(f"wrote {out}")
            return 1 if result.diverged else 0

    return main_guard(body)
