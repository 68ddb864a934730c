"""Wall time of the compare's stages in one run (the runs, the figures, the recording).

    python bench/bench_compare_stages.py [compare options…]

Runs ``python -m experiments.compare`` in this process with the stage functions wrapped in
timers and prints each stage's total (``run_jobs`` holds the loading of the kernels and the
per-method figures drawn while the other runs go on). Warm numba cache unless NUMBA_CACHE_DIR says
otherwise; ``--out`` defaults to a temporary folder.
"""

from __future__ import annotations

import sys
import tempfile
import time

START = time.perf_counter()
import experiments.compare as compare  # noqa: E402
import hdsim.sim.batch as batch  # noqa: E402
import hdsim.viz.figures as figures  # noqa: E402
import hdsim.viz.recording as recording  # noqa: E402

STAGES = [(batch, "run_jobs"), (batch, "compile_kernels"), (figures, "method_figures"),
          (figures, "comparison_figures"), (figures, "pi_summary"), (recording, "open_recording"),
          (recording, "log_run")]


def main() -> None:
    imports = time.perf_counter() - START
    took: dict[str, float] = {}
    for module, name in STAGES:
        real = getattr(module, name)

        def timed(*a, _real=real, _name=name, **k):
            start = time.perf_counter()
            try:
                return _real(*a, **k)
            finally:
                took[_name] = took.get(_name, 0.0) + time.perf_counter() - start

        setattr(module, name, timed)
    argv = sys.argv[1:]
    with tempfile.TemporaryDirectory() as out:
        compare.main(argv if "--out" in argv else [*argv, "--out", out])
    total = time.perf_counter() - START
    print(f"\n| stage | s |\n|---|---|\n| imports | {imports:.1f} |")
    for name, s in took.items():
        print(f"| {name} | {s:.1f} |")
    print(f"| whole process | {total:.1f} |")


if __name__ == "__main__":
    main()
