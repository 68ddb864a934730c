"""Many runs on a process pool, each writing its files as soon as it is done."""

from __future__ import annotations

import signal
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from tqdm import tqdm

from hdsim.config import Config
from hdsim.sim.io import write_run
from hdsim.sim.simulator import Run, simulate

Job = tuple[Config, str, Path]  # configuration, controller, folder for its run files


def _run_job(job: Job) -> Run:
    config, controller, folder = job
    run = simulate(config, controller)
    write_run(run, folder, with_config=False)
    return run


def _ignore_interrupts() -> None:
    """Workers finish the run they have; the parent decides what to cancel."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def run_jobs(jobs: list[Job], workers: int, desc: str) -> list[Run]:
    """Runs in job order; a progress bar counts finished runs. On Ctrl-C or SIGTERM the
    runs under way finish and are written, the rest are cancelled, and the interrupt goes on."""
    bar = tqdm(total=len(jobs), desc=desc, unit="run", file=sys.stderr)
    runs = []
    try:
        if workers > 1 and len(jobs) > 1:
            pool = ProcessPoolExecutor(max_workers=min(workers, len(jobs)),
                                       initializer=_ignore_interrupts)
            try:
                for future in [pool.submit(_run_job, job) for job in jobs]:
                    runs.append(future.result())
                    bar.update()
            finally:
                pool.shutdown(wait=True, cancel_futures=True)
        else:
            for job in jobs:
                runs.append(_run_job(job))
                bar.update()
    finally:
        bar.close()
    return runs
