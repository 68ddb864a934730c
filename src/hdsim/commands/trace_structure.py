"""Trace a structural rule: what FA1 and FA2 (or Sanner's rule) saw and decided.

    hdsim trace-structure --method fuzzy-rbf [--seed K] [--motor 1|2]
        [--duration S] [--config FILE] [--out DIR]

Runs one method on one seed, sample by sample (the same bits as a normal run), and records
FA1's α, β, t − t_α (eq 48) and FA2's ν_i, ω_i, t − t_i^α (eq 50) with the rules that fired,
or Sanner's |Ĉ_i| against its threshold. Prints what fired and writes
DIR/trace_<method>_seed<K>_motor<M>.png (default DIR: results/trace).
"""

from __future__ import annotations

from pathlib import Path

from hdsim.catalog import check_controller
from hdsim.cli import (
    Parser,
    UsageError,
    check_duration_out,
    check_writable,
    given,
    main_guard,
    out_lock,
)
from hdsim.config import load_config


def main(argv: list[str] | None = None) -> int:
    parser = Parser(prog="hdsim trace-structure", description=__doc__)
    parser.add_argument("--method", required=True, help="fuzzy-wavelet, fuzzy-rbf, fuzzy-fourier, "
                        "sanner-wavelet, or another crisp fuzzy method on one queue")
    parser.add_argument("--seed", type=int, default=0, help="sim.seed (default 0)")
    parser.add_argument("--motor", type=int, default=1, help="1 or 2 (default 1)")
    parser.add_argument("--duration", type=float, help="simulated seconds (default 60)")
    parser.add_argument("--config", type=Path, help="YAML file overriding the defaults")
    parser.add_argument("--out", type=Path, help="output folder (default results/trace)")

    def body() -> int:
        args = parser.parse_args(argv)
        check_duration_out(args)
        check_controller(args.method)
        if args.motor not in (1, 2):
            raise UsageError(f"--motor: expected 1 or 2, got {given(args, 'motor')}")
        if not 0 <= args.seed < 2**31:
            raise UsageError(f"--seed: expected a whole number in [0, 2^31), got {given(args, 'seed')}")
        config = load_config(args.config, sim={"seed": args.seed,
                                               "duration": args.duration or 60.0})
        out = args.out or Path("results") / "trace"
        check_writable(out)

        from hdsim.viz.structure import summary, trace_run
        from hdsim.viz.structure_plot import trace_figure

        path = out / f"trace_{args.method}_seed{args.seed}_motor{args.motor}.png"
        with out_lock(out, "a structure trace", [path]):    # the other traces' figures stay
            try:
                trace = trace_run(config, args.method, args.motor)
            except ValueError as exc:
                raise UsageError(f"--method: {exc}") from None
            print(summary(trace))
            trace_figure(trace, path)
        print(f"wrote {path}")
        return 0

    return main_guard(body)

