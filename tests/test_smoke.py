"""Headless smoke runs of the two commands users type, checking every file they leave."""

import csv
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from hdsim import REPO_ROOT
from hdsim.controllers.base import CONTROLLERS

TIMESERIES_COLUMNS = {"t_s", "motor", "e_counts", "u_V", "u_k_V", "u_a_V", "u_sl_V", "n_nodes"}
CSV_COLUMNS = {"method", "seed", "motor", "pi_index", "avg_nodes_last20s", "max_abs_e_counts",
               "sliding_fraction"}
METHODS = ["fuzzy-wavelet", "fuzzy-fourier", "pi", "fuzzy-rbf", "sanner-wavelet"]


def _rerun_binary():
    here = Path(sys.executable).parent / "rerun"
    return str(here) if here.exists() else shutil.which("rerun")


def _check_run_folder(folder: Path):
    table = pq.read_table(folder / "timeseries.parquet")
    assert TIMESERIES_COLUMNS <= set(table.column_names)
    assert set(table.column("motor").to_pylist()) == {1, 2}
    assert pq.read_table(folder / "events.parquet").num_rows >= 0
    summary = json.loads((folder / "summary.json").read_text())
    assert len(summary["motors"]) == 2


def test_compare_smoke(tmp_path):
    out = tmp_path / "cmp"
    proc = subprocess.run([sys.executable, "-m", "experiments.compare", "--duration", "2",
                           "--out", str(out), "--rerun", "save"], capture_output=True, text=True,
                          cwd=REPO_ROOT, timeout=600)
    assert proc.returncode == 0, proc.stderr
    for method in METHODS:
        assert method in proc.stdout
        _check_run_folder(out / "runs" / method / "seed0")
    with open(out / "compare.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert CSV_COLUMNS <= set(rows[0])
    assert {r["method"] for r in rows} == set(METHODS) and len(rows) == 2 * len(METHODS)
    assert "PI index, thesis" in (out / "compare.md").read_text()
    assert (out / "config.yaml").exists()
    figures = {p.name for p in (out / "figures").glob("*.png")}
    for name in ("tracking_error.png", "node_count.png", "learned_friction.png",
                 "node_positions_fuzzy-wavelet.png", "node_histograms_fuzzy-wavelet.png",
                 "u_parts_fuzzy-wavelet.png"):
        assert name in figures
    assert not list(out.rglob("*.tmp"))                      # nothing half-written
    rrd = out / "compare.rrd"
    assert rrd.stat().st_size > 0
    rerun = _rerun_binary()
    if rerun is None:
        pytest.skip("rerun CLI not installed")
    verify = subprocess.run([rerun, "rrd", "verify", str(rrd)], capture_output=True, text=True,
                            timeout=300)
    assert verify.returncode == 0, verify.stdout + verify.stderr


@pytest.mark.parametrize("name", CONTROLLERS.names())
def test_hdsim_run_every_controller(tmp_path, name):
    out = tmp_path / name
    proc = subprocess.run([sys.executable, "-m", "hdsim", "run", "--controller", name,
                           "--duration", "0.5", "--out", str(out), "--rerun", "off"],
                          capture_output=True, text=True, cwd=REPO_ROOT, timeout=300)
    assert proc.returncode in (0, 1), proc.stderr  # 1: the run diverged, and says so
    _check_run_folder(out)
    assert (out / "config.yaml").exists()


def test_bench_scripts_run():
    """The benchmarks run (their timings live in docs/PERFORMANCE.md, not in tests)."""
    for args in (["bench/bench_controllers.py", "--repeats", "1", "--samples", "20"],
                 ["bench/bench_run.py", "--duration", "0.2", "--methods", "pi,fuzzy-wavelet"],
                 ["bench/bench_compare.py", "--repeats", "1", "--duration", "0.2",
                  "--rerun", "off"]):
        proc = subprocess.run([sys.executable, *args], capture_output=True, text=True,
                              cwd=REPO_ROOT, timeout=600)
        assert proc.returncode == 0, proc.stderr
        assert "|" in proc.stdout


def test_missing_viewer_neither_hangs_nor_loses_the_file(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "hdsim", "run", "--controller", "pi",
                           "--duration", "0.3", "--out", str(out),
                           "--rerun", "connect=rerun+http://127.0.0.1:9/proxy"],
                          capture_output=True, text=True, cwd=REPO_ROOT, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "no viewer" in proc.stdout
    assert (out / "run.rrd").stat().st_size > 0
