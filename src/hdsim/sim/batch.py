"""Many runs on dask.distributed, resumable.

Each run is stored under a hash of what produced it (its whole configuration, the
controller, and the hdsim code and model), written atomically; a run whose result is
already there is not computed again. An entry is done once its ``manifest.json`` is
written (last): the size and sha256 of its own files (metrics.json, run.npz: the Run
without the time series its timeseries.parquet holds) and of the run's files
(timeseries.parquet, events.parquet, summary.json). On reading, a missing,
truncated or edited file is reported in one line and the run is computed again; stale
temporary files of an interrupted write are removed. The entry is data only (JSON, and
numpy arrays read without pickle), checked key by key, type by type and shape by shape:
whoever can write to the folder can make its numbers wrong, as by editing compare.csv,
but nothing in it is ever run. Runs execute on a LocalCluster in this process
(``workers`` processes; 1 = in this process) or on an existing cluster (``scheduler``);
``cluster`` holds one LocalCluster for the many batches of a study.
Ctrl-C or SIGTERM: the runs under way are cancelled, the finished ones stay, and the
skipped ones are listed.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import sys
import threading
import zipfile
from collections.abc import Callable
from concurrent.futures import CancelledError, Future
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path

from tqdm import tqdm

from hdsim import PACKAGE, code_fingerprint, signals
from hdsim.config import Config
from hdsim.controllers.python_api import file_spec_path, is_python_controller, source_fingerprint
from hdsim.friction.profiles import has_members
from hdsim.inputs import open_regular, read_text
from hdsim.kernel_cache import prepare_worker
from hdsim.params import ConfigError, short
from hdsim.sim.compile import compile_loop
from hdsim.sim.io import (
    read_run_data,
    record_results,
    remove_stale_temporaries,
    write_run,
    write_run_data,
    write_text,
)
from hdsim.sim.metrics import METRIC_KEYS, METRICS, motor_metrics
from hdsim.sim.simulator import Run, simulate


@dataclass(frozen=True)
class Job:
    config: Config
    controller: str
    folder: Path           # where the run's files go
    keep: bool = False     # hand the whole Run back (for figures), not only its metrics
    files: bool = True     # write the run's files to folder (a calibration keeps metrics only)
    # set by run_jobs, for the process that runs it (a worker in another folder, started
    # before an edit): the hdsim code and the Python controller's code its key was made from,
    # and the file a file.py:Class name stands for where it was given
    code: str | None = None
    controller_code: str | None = None
    source_file: Path | None = None

    @property
    def name(self) -> str:
        """The run in messages: its controller and seed, and its friction family member
        where the profile has members (a compare --members or a calibration runs several)."""
        profile = self.config.friction.profile
        member = f" member {profile.seed}" if has_members(profile.name) else ""
        return f"{self.controller}{member} seed {self.config.sim.seed}"


@dataclass
class Result:
    metrics: list[dict]    # motor_metrics of motors 1 and 2
    run: Run | None        # the Run when the job asked to keep it
    cached: bool
    failure: str | None = None   # why the run stopped early (it diverged or its controller failed)


def job_key(job: Job) -> str:
    """The cache entry of a job: its config, the contents of the files the config names (a
    rule table, a path CSV), the controller and the code that computes it (a Python
    controller's own file and the modules it imports from beside it included, as this
    process imported them)."""
    job = pinned(job)
    what = {"config": job.config.as_dict(), "files": job.config.file_digests(),
            "controller": job.controller, "code": job.code}
    if job.controller_code is not None:
        what["controller_code"] = job.controller_code
    return hashlib.sha256(json.dumps(what, sort_keys=True).encode()).hexdigest()[:24]


def pinned(job: Job) -> Job:
    """``job`` with the code its key names (this process's hdsim and Python controller) and
    the file its controller's name stands for here, for the process that will run it."""
    if job.code is not None:
        return job
    python = is_python_controller(job.controller)
    source_file = file_spec_path(job.controller) if python else None
    return replace(job, code=code_fingerprint(), source_file=source_file,
                   controller_code=source_fingerprint(job.controller) if python else None)


class OtherCode(ConfigError):
    """The process given a job would run other code than its key names; nothing was run."""


def check_code(job: Job) -> None:
    """Raise OtherCode if this process's hdsim or its import of the job's Python controller
    is not the code the job's key was made from (``pinned``)."""
    if job.code is not None and code_fingerprint() != job.code:
        raise OtherCode(f"{job.name}: a worker's hdsim "
                        f"({PACKAGE}) is not the code of this process's; not run, nothing cached")
    if job.controller_code is None:
        return
    here = source_fingerprint(job.controller, job.source_file)
    if here != job.controller_code:
        where = job.source_file or job.controller.rpartition(":")[0]
        raise OtherCode(f"{job.name}: the code of {where} a "
                        f"worker would run is not what the run's cache key was made from (another "
                        f"copy, or edited since the command started); not run, nothing cached")


SCHEDULER_TIMEOUT_S = 5.0     # to connect to a dask scheduler
MANIFEST = "manifest.json"
SKIPPED_LISTED = 10            # runs named when a batch is interrupted; the rest counted
# what reading a damaged entry raises: unreadable (OSError), not JSON or not as written
# (ValueError, UnicodeDecodeError among them), a broken run.npz (zipfile, numpy); anything
# else is a bug of the reader and is raised, not taken for damage
DAMAGED = (OSError, ValueError, EOFError, zipfile.BadZipFile)
MAX_ENTRY_TEXT_BYTES = 2**20          # an entry's manifest.json or metrics.json: a few kB
RUN_FILES = ("timeseries.parquet", "events.parquet", "summary.json")


def run_files(jobs: list[Job]) -> list[Path]:
    """The files the runs of ``jobs`` leave in their folders."""
    return [job.folder / name for job in jobs if job.files for name in RUN_FILES]


def _digest(path: Path) -> list:
    """[size in bytes, sha256] of a regular file (a FIFO put there: a ConfigError, not a wait)."""
    h = hashlib.sha256()
    with open_regular(path, path.name) as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
        return [os.fstat(f.fileno()).st_size, h.hexdigest()]


def _load(job: Job, entry: Path) -> Result | None:
    """The cached result of job, or None: not there, or found damaged (then discarded)."""
    manifest = entry / MANIFEST
    if not manifest.exists():
        return None
    try:
        recorded = json.loads(read_text(manifest, MANIFEST, MAX_ENTRY_TEXT_BYTES))
        if not (isinstance(recorded, dict) and set(recorded) == {"entry", "run"}
                and isinstance(recorded["entry"], dict) and isinstance(recorded["run"], dict)
                and "metrics.json" in recorded["entry"]
                and set(recorded["entry"]) <= {"metrics.json", "run.npz"}
                and set(recorded["run"]) <= set(RUN_FILES)):
            raise ValueError(f"{MANIFEST} is not as written")
        if recorded["run"] and not any((job.folder / n).exists() for n in recorded["run"]):
            return None                       # its files removed (an older run's): compute it
        files = {entry / n: d for n, d in recorded["entry"].items()}
        files.update({job.folder / n: d for n, d in recorded["run"].items()})
        if job.keep and entry / "run.npz" not in files:
            return None                       # stored without its Run: compute it again
        for path, digest in files.items():
            if not path.exists() or _digest(path) != digest:
                raise ValueError(f"{path.name} {'missing' if not path.exists() else 'changed'}")
        metrics, failure = _metrics(job, json.loads(read_text(entry / "metrics.json", "metrics.json",
                                                              MAX_ENTRY_TEXT_BYTES)))
        timeseries = job.folder / "timeseries.parquet" if recorded["run"] else None   # its samples
        run = read_run_data(entry / "run.npz", job.config, job.controller, timeseries) if job.keep else None
    except DAMAGED as exc:
        print(f"cache: {job.name} ({entry.name}) is damaged "
              f"({short(str(exc), 80)}); computing it again", file=sys.stderr)
        shutil.rmtree(entry, ignore_errors=True)
        return None
    return Result(metrics, run, cached=True, failure=failure)


def _metrics(job: Job, data) -> tuple[list[dict], str | None]:
    """metrics.json of job's entry as written (the motor_metrics of motors 1 and 2, and why
    the run stopped early or null), else ValueError."""
    def typed(v, kind: type) -> bool:
        if kind is bool:
            return isinstance(v, bool)
        return isinstance(v, (int, float)) and not isinstance(v, bool)

    def as_written(m, motor: int) -> bool:
        return (isinstance(m, dict) and set(m) == set(METRIC_KEYS)
                and all(typed(m[k.name], k.kind) for k in METRICS)
                and (m["controller"], m["seed"], m["motor"], m["diverged"])
                == (job.controller, job.config.sim.seed, motor, data["failure"] is not None))

    if not (isinstance(data, dict) and set(data) == {"motors", "failure"}
            and isinstance(data["failure"], (str, type(None)))
            and isinstance(data["motors"], list) and len(data["motors"]) == 2
            and all(as_written(m, motor) for motor, m in enumerate(data["motors"], 1))):
        raise ValueError("metrics.json is not as written")
    return data["motors"], data["failure"]


def _run_job(job: Job, entry: Path) -> Result | OtherCode:
    """``job`` run and cached; an OtherCode (returned, not raised: a worker would log a
    raised one as a traceback) if this process would run other code than its key names."""
    try:
        check_code(job)
    except OtherCode as exc:
        return exc
    run = simulate(job.config, job.controller, source_file=job.source_file)
    if job.files:
        write_run(run, job.folder, with_config=False)
    metrics = [motor_metrics(run, m) for m in (1, 2)]
    if job.keep:
        write_run_data(run, entry / "run.npz", samples=not job.files)   # else in timeseries.parquet
    write_text(entry / "metrics.json", json.dumps({"motors": metrics, "failure": run.diverged}))
    names = ["metrics.json"] + (["run.npz"] if job.keep else [])
    manifest = {"entry": {n: _digest(entry / n) for n in names},
                "run": {n: _digest(job.folder / n) for n in RUN_FILES} if job.files else {}}
    write_text(entry / MANIFEST, json.dumps(manifest))        # last: marks the entry done
    return Result(metrics, run if job.keep else None, cached=False, failure=run.diverged)


def run_jobs(jobs: list[Job], cache: Path, desc: str, workers: int = 1,
             scheduler: str | None = None,
             on_result: Callable[[int, Result], None] | None = None) -> list[Result]:
    """Run ``jobs``, each once: its result read from ``cache`` if there and intact, else
    computed and stored there.

    Args:
        jobs: what to run (``Job``: config, controller, the folder for its files).
        cache: the folder of the cached results (one entry per ``job_key``).
        desc: the progress bar's label.
        workers: local dask worker processes; 1 runs every job in this process.
        scheduler: the address of an existing dask scheduler (overrides ``workers``).
        on_result: called here as ``on_result(i, result)`` for each job as soon as its
            result is there (the cached ones first), so that work on finished runs overlaps
            the runs still under way.

    Returns:
        One ``Result`` per job, in job order (metrics of motors 1 and 2, the Run if the job
        asked to keep it, whether it came from the cache, why it stopped early).

    Raises:
        KeyboardInterrupt: Ctrl-C or SIGTERM: the runs under way are cancelled, the finished
            ones kept in the cache, the skipped ones listed on stderr.
        OSError: the cache or a run's folder cannot be written.

    The runs' files are added to the results record of the command's folder (``cache``'s
    parent) before any is written, so that a command stopped half-way leaves none of them
    unrecorded.
    """
    pins = [pinned(job) for job in jobs]        # what a worker is sent
    entries = [cache / job_key(job) for job in pins]
    record_results(cache.parent, run_files(jobs))
    for folder in [*entries, *(job.folder for job in jobs)]:
        remove_stale_temporaries(folder)
    results: list[Result | None] = [_load(j, e) for e, j in zip(entries, jobs, strict=True)]
    todo = [i for i, r in enumerate(results) if r is None]
    print(f"{desc}: {len(jobs) - len(todo)} of {len(jobs)} runs already done, "
          f"{len(todo)} to run", file=sys.stderr)
    done = on_result or (lambda i, result: None)
    for i, r in enumerate(results):
        if r is not None:
            done(i, r)
    bar = tqdm(total=len(todo), desc=desc, unit="run", file=sys.stderr)
    try:
        if todo and (scheduler or workers > 1):
            _distributed(pins, entries, todo, results, bar, workers, scheduler, done)
        else:
            for i in todo:
                check_code(pins[i])             # a file edited since the key was made
                results[i] = _checked(_run_job(jobs[i], entries[i]))
                bar.update()
                done(i, results[i])
    except KeyboardInterrupt:
        skipped = [jobs[i].name                                          # runs that finished
                   for i, r in enumerate(results)                       # while cancelling count
                   if r is None and not (entries[i] / MANIFEST).exists()]  # as done
        if skipped:
            more = f" and {len(skipped) - SKIPPED_LISTED} more" if len(skipped) > SKIPPED_LISTED else ""
            print(f"skipped {len(skipped)} runs: {', '.join(skipped[:SKIPPED_LISTED])}{more}",
                  file=sys.stderr)
        raise
    finally:
        bar.close()
    return results


def compile_kernels(jobs: list[Job], idle: Callable[[], None] = lambda: None) -> None:
    """Compile the loop here, once for each controller of ``jobs`` (``sim.compile``): the
    workers then load the kernels from numba's cache instead of all compiling the same
    ones at once. ``idle()`` is called (at least once) when the compile leaves a core free."""
    for controller in dict.fromkeys(job.controller for job in jobs):
        compile_loop(next(job.config for job in jobs if job.controller == controller), controller,
                     idle)


def _distributed(jobs, entries, todo, results, bar, workers, scheduler, done) -> None:
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    # the workers start (and import hdsim) once the compile here leaves a core free: at once
    # when the kernels are cached, else while the last kernel compiles on one core
    starting: list[Future] = []

    def start() -> None:
        if not starting:
            starting.append(_in_thread(_start_cluster, scheduler, min(workers, len(todo))))

    try:
        compile_kernels([jobs[i] for i in todo], start)
        start()
        try:
            cluster, client = starting[0].result()
        except (OSError, TimeoutError) as exc:     # gone since check_scheduler asked it
            raise SchedulerLost(f"the Dask scheduler {scheduler} went away before the runs "
                                f"started ({short(str(exc), 60)}); no run was sent to it") from None
        except RuntimeError as exc:                # "Nanny failed to start": a local worker
            if scheduler or signals.signalled():   # process ended as it started (SIGTERM, OOM)
                raise
            signals.kill_children()                # the workers that did start
            raise SchedulerLost(f"the local Dask cluster did not start ({str(exc).rstrip('.')}: a "
                                f"worker process ended): {_kept(results)}; run the command "
                                "again to compute them") from None
    except BaseException:              # Ctrl-C or a failed compile: close it once it is up
        if starting and not signals.signalled():
            starting[0].add_done_callback(_close_started)
        raise
    try:
        futures = {client.submit(_run_job, jobs[i], entries[i], pure=False): i for i in todo}
        try:
            for future in as_completed(futures):
                i = futures[future]
                try:
                    results[i] = _checked(future.result())
                except CancelledError as exc:               # the scheduler went away
                    if signals.signalled():
                        raise KeyboardInterrupt from None
                    reason = getattr(exc, "reason", None) or type(exc).__name__
                    raise SchedulerLost(
                        f"the Dask scheduler {scheduler or 'of this process'} went away "
                        f"({reason}): {_kept(results)}; run the command again to compute "
                        "them") from None
                except KilledWorker:                        # the run ends its process
                    if signals.signalled():
                        raise KeyboardInterrupt from None
                    raise SchedulerLost(
                        f"{jobs[i].name} ended every worker process that ran it (the run crashes "
                        f"the interpreter or runs out of memory): "
                        f"{_kept(results)}") from None
                bar.update()
                done(i, results[i])
        finally:
            client.cancel(list(futures))
    finally:
        if not signals.signalled():
            _close(cluster, client)
        elif cluster is not None:      # the process is ending: main_guard kills the workers
            signals.kill_children()    # (a close waits for the runs under way), here at once,
            for i in todo:             # and what a killed write left is removed
                for folder in (entries[i], jobs[i].folder):
                    remove_stale_temporaries(folder)
                    if folder.is_dir() and not any(folder.iterdir()):
                        folder.rmdir()


def _kept(results: list) -> str:
    """How many of a batch's runs finished (cached) and how many did not."""
    finished = sum(r is not None for r in results)
    return (f"{finished} of {len(results)} runs finished (kept in the cache), "
            f"{len(results) - finished} did not")


class SchedulerLost(ConfigError):
    """The Dask scheduler went away during a batch, or the local cluster did not start; the
    runs finished before are cached."""


def _checked(result: Result | OtherCode) -> Result:
    if isinstance(result, OtherCode):
        raise result
    return result


def _in_thread(function, *args) -> Future:
    """``function(*args)`` in a daemon thread: a process that ends on a signal does not wait
    for it (an executor's thread it would, at exit, however long a scheduler takes to answer)."""
    future: Future = Future()

    def run() -> None:
        try:
            future.set_result(function(*args))
        except BaseException as exc:
            future.set_exception(exc)

    threading.Thread(target=run, name="hdsim cluster start", daemon=True).start()
    return future


def _close_started(starting) -> None:
    if starting.exception() is None:
        _close(*starting.result())


def _close(cluster, client) -> None:
    client.close()
    if cluster is not None:
        cluster.close()


@contextmanager
def cluster(workers: int, scheduler: str | None):
    """The address of a dask scheduler for a whole study of many ``run_jobs`` calls:
    ``scheduler`` if given, None for ``workers`` <= 1 (every run in this process), else the
    LocalCluster ``run_jobs`` starts for itself (``_start_cluster``), closed at the end but
    not after a signal: main_guard kills the workers (a close waits for the runs under way)."""
    if scheduler or workers <= 1:
        yield scheduler
        return
    local, client = _start_cluster(None, workers)
    try:
        yield local.scheduler_address
    finally:
        if not signals.signalled():
            _close(local, client)


def _start_cluster(scheduler: str | None, workers: int):
    """(the LocalCluster or None, a Client of it or of ``scheduler``), every worker with
    hdsim imported."""
    from distributed import Client, LocalCluster

    # the scheduler always serves HTTP (8787 unless told): a free port on localhost, no
    # dashboard on it, so a busy 8787 gives no warning
    cluster = None if scheduler else LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=True,
        dashboard_address="127.0.0.1:0", scheduler_kwargs={"dashboard": False},
        silence_logs=logging.ERROR)
    # a lost scheduler's reconnect tracebacks, a killed worker's task "marked as failed":
    # run_jobs says what happened in one line
    for name in ("distributed.client", "distributed.utils", "distributed.scheduler"):
        logging.getLogger(name).setLevel(logging.CRITICAL)
    try:
        client = Client(scheduler or cluster, timeout=SCHEDULER_TIMEOUT_S)
        client.run(prepare_worker, __name__)
    except BaseException:
        if cluster is not None:
            cluster.close()
        raise
    return cluster, client
