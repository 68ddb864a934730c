"""16 runs on 1 and on 2 dask workers: wall times and their ratio, measured in one call.

    python bench/bench_workers.py [--duration 10] [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import hdsim.catalog  # noqa: F401
from hdsim.config import load_config
from hdsim.params import overlay
from hdsim.sim.batch import Job, run_jobs


def timed(workers: int, duration: float) -> float:
    base = load_config(sim={"duration": duration})
    with tempfile.TemporaryDirectory() as tmp:       # an empty cache: every run computed
        out = Path(tmp)
        jobs = [Job(overlay(base, {"sim": {"seed": s}}), m, out / m / str(s))
                for m in ("pi", "fuzzy-wavelet") for s in range(8)]
        start = time.perf_counter()
        run_jobs(jobs, out / "cache", f"{workers} worker(s)", workers)
        return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    one = [timed(1, args.duration) for _ in range(args.repeats)]
    two = [timed(2, args.duration) for _ in range(args.repeats)]
    m1, m2 = statistics.median(one), statistics.median(two)
    print(f"| 16 runs of {args.duration:g} s | 1 worker (s) | 2 workers (s) | ratio |")
    print("|---|---|---|---|")
    print(f"| median of {args.repeats} | {m1:.1f} | {m2:.1f} | {m2 / m1:.2f} |")


if __name__ == "__main__":
    main()
