"""The run cache: a damaged entry reported and recomputed, stale temporaries removed, what
a cancelled batch reports, and the order results are heard in (reliability, issue 14)."""

import json
import os

import numpy as np
import pytest
from reliability_helpers import _jobs

from hdsim.sim import batch
from hdsim.sim.batch import MANIFEST

# -- the run cache ---------------------------------------------------------------------------


@pytest.mark.parametrize("damage", ["truncate run.npz", "truncate metrics.json",
                                    "edit metrics.json", "truncate timeseries.parquet",
                                    "remove events.parquet", "fifo manifest.json",
                                    "fifo metrics.json", "fifo run.npz", "fifo summary.json"])
def test_a_damaged_cache_entry_is_reported_discarded_and_recomputed(tmp_path, capsys, damage,
                                                                    bounded):
    jobs = _jobs(tmp_path)
    cache = tmp_path / "cache"
    first = batch.run_jobs(jobs, cache, "t")[0]
    entry = cache / batch.job_key(jobs[0])
    action, name = damage.split()
    path = (entry if name in ("run.npz", "metrics.json", MANIFEST) else jobs[0].folder) / name
    if action == "truncate":
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    elif action == "edit":
        path.write_text(path.read_text().replace('"pi_index": ', '"pi_index": -12345 + 0 * '))
    elif action == "fifo":            # put there by someone: read, it blocked the batch for ever
        path.unlink()
        os.mkfifo(path)
    else:
        path.unlink()
    capsys.readouterr()
    again = batch.run_jobs(jobs, cache, "t")[0]
    err = capsys.readouterr().err
    damaged = [ln for ln in err.splitlines() if "damaged" in ln]
    assert len(damaged) == 1 and name in damaged[0]
    assert "0 of 1 runs already done" in err and not again.cached
    assert json.dumps(again.metrics) == json.dumps(first.metrics)
    third = batch.run_jobs(jobs, cache, "t")[0]
    assert third.cached and json.dumps(third.metrics) == json.dumps(first.metrics)
    assert np.array_equal(third.run.series["e_counts"], first.run.series["e_counts"])


def test_stale_temporary_files_are_removed(tmp_path):
    jobs = _jobs(tmp_path, keep=False)
    cache = tmp_path / "cache"
    entry = cache / batch.job_key(jobs[0])
    entry.mkdir(parents=True)
    stale = [entry / ".run.npz.abc123.hdsim-tmp", entry / ".metrics.json.x.hdsim-tmp"]
    jobs[0].folder.mkdir(parents=True)
    stale.append(jobs[0].folder / ".timeseries.parquet.q.hdsim-tmp")
    for p in stale:
        p.write_bytes(b"")
    batch.run_jobs(jobs, cache, "t")
    assert not any(p.exists() for p in stale)


def test_skipped_count_leaves_out_runs_finished_while_cancelling(tmp_path, capsys, monkeypatch):
    jobs = _jobs(tmp_path, keep=False, n=3)
    real = batch._run_job

    def finish_then_interrupt(job, entry):
        if job is jobs[1]:
            real(job, entry)                     # done and stored, but never collected
            raise KeyboardInterrupt
        return real(job, entry)

    monkeypatch.setattr(batch, "_run_job", finish_then_interrupt)
    with pytest.raises(KeyboardInterrupt):
        batch.run_jobs(jobs, tmp_path / "cache", "t")
    err = capsys.readouterr().err
    assert err[err.index("skipped"):].splitlines()[0] == "skipped 1 runs: pi member 0 seed 2"


def test_a_run_is_named_by_its_member_where_its_profile_has_members(tmp_path):
    from dataclasses import replace

    from hdsim.params import overlay

    (job,) = _jobs(tmp_path, keep=False, n=1)
    member = replace(job, config=overlay(job.config, {"friction": {"profile": {"seed": 5}}}))
    two_lobe = replace(job, config=overlay(job.config, {"friction": {"profile": {"name": "two-lobe"}}}))
    assert (member.name, two_lobe.name) == ("pi member 5 seed 0", "pi seed 0")


def test_an_interrupted_batch_names_ten_skipped_runs_and_counts_the_rest(tmp_path, capsys, monkeypatch):
    jobs = _jobs(tmp_path, keep=False, n=13)

    def interrupt(job, entry):
        raise KeyboardInterrupt

    monkeypatch.setattr(batch, "_run_job", interrupt)
    with pytest.raises(KeyboardInterrupt):
        batch.run_jobs(jobs, tmp_path / "cache", "t")
    err = capsys.readouterr().err
    line = err[err.index("skipped"):].splitlines()[0]
    assert line == ("skipped 13 runs: " + ", ".join(f"pi member 0 seed {s}" for s in range(10))
                    + " and 3 more")


def test_on_result_hears_of_every_job_once_the_cached_ones_first(tmp_path):
    jobs = _jobs(tmp_path, keep=True, n=3)
    cache = tmp_path / "cache"
    batch.run_jobs(jobs[1:2], cache, "t")                    # job 1 is cached from here on
    heard = []
    results = batch.run_jobs(jobs, cache, "t", on_result=lambda i, r: heard.append((i, r.cached)))
    assert heard == [(1, True), (0, False), (2, False)]
    assert [r.cached for r in results] == [False, True, False]
