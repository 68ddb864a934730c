"""The thesis's comparison (section 6.5) on the simulated robot.

    hdsim compare [--config FILE] [--duration S] [--seeds K] [--members LIST] [--out DIR]
                  [--methods A,B,…] [--rerun off|save|spawn|connect[=URL]]
                  [--workers N] [--scheduler ADDRESS]

Runs every method on the same plant, seed and reference, both motors, and prints the
table with the thesis's values beside the simulated ones. --members 0-7 (or 0,3,5) runs
each method on every (member, seed) pair of the friction family (friction.profile.seed =
member): the tables, t-tests and verdict then go over all pairs, compare.md adds a table per
member, and the runs are under runs/<method>/member<j>/seed<k>. Writes under DIR (default
results/compare/): compare.csv, compare.md (ending in the verdict line), verdict.json,
config.yaml, figures/*.png, compare.rrd and
runs/<method>/seed<k>/{timeseries.parquet, events.parquet, summary.json}.
"""

from __future__ import annotations

import os
from pathlib import Path

from hdsim.cli import (
    MAX_SEEDS,
    Parser,
    add_batch,
    add_common,
    check_batch,
    check_common,
    check_count,
    check_kept,
    duration_override,
    main_guard,
    out_lock,
    parse_methods,
)
from hdsim.commands import CONFIGS
from hdsim.config import naming_file
from hdsim.sim.simulator import check_runs
from hdsim.study.compare import (
    check_members,
    compare,
    compare_jobs,
    config_text,
    parse_members,
    read_compare_config,
)

DEFAULT_CONFIG = CONFIGS / "compare.yaml"


def main(argv: list[str] | None = None) -> int:
    parser = Parser(prog="hdsim compare", description=__doc__)
    add_common(parser)
    parser.add_argument("--seeds", type=int, help="seeds per method (default from the config)")
    parser.add_argument("--methods", help="comma-separated controller names")
    parser.add_argument("--members", help="friction family members, e.g. 0-7 or 0,3,5 (default: "
                                          "the config's one profile)")
    add_batch(parser)

    def body() -> int:
        args = parser.parse_args(argv)
        mode, url = check_common(args)
        constants = Path(os.path.relpath(args.config or DEFAULT_CONFIG))     # as compare.md says it
        config, methods, seeds, members = read_compare_config(args.config or constants,
                                                              sim=duration_override(args))
        if args.methods is not None:
            methods = parse_methods(args.methods)
        if args.seeds is not None:
            seeds = check_count(args, "seeds", 1, MAX_SEEDS)
        if args.members is not None:
            members = parse_members(args.members)
        with naming_file(args.config or constants):
            check_members(config, members, "--members" if args.members else "config key 'compare.members'")
        workers, out = check_batch(args, "compare", "cache", "runs", "figures")
        check_kept(args.config, out / "config.yaml", config_text(config, methods, seeds, members))
        check_runs([config])
        print(f"constant set: {constants}")
        _, _, _, files = compare_jobs(config, methods, seeds, out, mode, members)
        with out_lock(out, "a compare", files):
            return compare(config, methods, seeds, out, mode, url, workers, args.scheduler,
                           constants, members)

    return main_guard(body)

