"""Wall time and peak memory of the default compare (`python -m experiments.compare`),
run as a user runs it, in a child process: once with an empty numba cache (the first run
after installing or editing hdsim compiles the kernels), then repeatedly with the cache
in place. Medians of the repeated runs.

    python bench/bench_compare.py [--repeats 3] [extra compare options…]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time


def one(extra: list[str], env: dict | None = None) -> float:
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "experiments.compare", "--out", out, *extra],
                       check=True, capture_output=True, env=env)
        return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    args, extra = parser.parse_known_args()
    with tempfile.TemporaryDirectory() as cache:
        cold = one(extra, {**os.environ, "NUMBA_CACHE_DIR": cache})
    one(extra)                                   # fills hdsim's own numba cache if empty
    walls = [one(extra) for _ in range(args.repeats)]
    peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    print("| compare | cold numba cache (s) | warm, median (s) | warm runs (s) | "
          "peak RSS of one process (MB) |")
    print("|---|---|---|---|---|")
    print(f"| {' '.join(extra) or 'defaults'} | {cold:.1f} | {statistics.median(walls):.1f} | "
          f"{', '.join(f'{w:.1f}' for w in walls)} | {peak_mb:.0f} |")


if __name__ == "__main__":
    main()
