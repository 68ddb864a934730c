"""Wall time and peak memory of the default compare (`python -m experiments.compare`),
run as a user runs it, in a child process. Medians of repeated runs.

    python bench/bench_compare.py [--repeats 3] [extra compare options…]
"""

from __future__ import annotations

import argparse
import resource
import statistics
import subprocess
import sys
import tempfile
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    args, extra = parser.parse_known_args()
    walls = []
    for _ in range(args.repeats):
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            subprocess.run([sys.executable, "-m", "experiments.compare", "--out", out, *extra],
                           check=True, capture_output=True)
            walls.append(time.perf_counter() - start)
    peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    print("| compare | wall, median (s) | runs | peak RSS of one process (MB) |")
    print("|---|---|---|---|")
    print(f"| {' '.join(extra) or 'defaults'} | {statistics.median(walls):.1f} | "
          f"{', '.join(f'{w:.1f}' for w in walls)} | {peak_mb:.0f} |")


if __name__ == "__main__":
    main()
