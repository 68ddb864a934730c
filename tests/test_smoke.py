"""Headless smoke runs of the two commands users type, checking every file they leave."""

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from conftest import default_sigint
from reliability_helpers import _main

from hdsim import REPO_ROOT
from hdsim.catalog import CONTROLLERS
from hdsim.network.network import EVENT_FIELDS
from hdsim.signals import STOP_S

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
    events = pq.read_table(folder / "events.parquet")
    assert tuple(events.column_names) == ("motor", *EVENT_FIELDS)
    motor, change, n_nodes = (np.asarray(t.column(c)) for t, c in
                              ((events, "motor"), (events, "change"), (table, "n_nodes")))
    last = {m: n_nodes[np.asarray(table.column("motor")) == m][-1] for m in (1, 2)}
    # the events are every node change: what they add up to is each motor's network at the end
    assert {m: int(change[motor == m].sum()) for m in (1, 2)} == last
    summary = json.loads((folder / "summary.json").read_text())
    assert len(summary["motors"]) == 2


def test_compare_smoke(default_compare):
    proc, out = default_compare          # conftest.py: the 5 s default compare, run once
    assert proc.returncode == 0, proc.stderr
    for method in METHODS:
        assert method in proc.stdout
        _check_run_folder(out / "runs" / method / "seed0")
    with open(out / "compare.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert CSV_COLUMNS <= set(rows[0])
    assert {r["method"] for r in rows} == set(METHODS) and len(rows) == 2 * len(METHODS)
    md = (out / "compare.md").read_text()
    assert "PI index, thesis" in md
    verdict = json.loads((out / "verdict.json").read_text())     # issue 30, item 9
    assert verdict["line"] in md and verdict["line"] in proc.stdout
    assert (out / "config.yaml").exists()
    figures = {p.name for p in (out / "figures").glob("*.png")}
    for name in ("tracking_error.png", "node_count.png", "learned_friction.png",
                 "node_positions_fuzzy-wavelet.png", "node_histograms_fuzzy-wavelet.png",
                 "u_parts_fuzzy-wavelet.png"):
        assert name in figures
    assert not list(out.rglob("*.hdsim-tmp"))                      # nothing half-written
    rrd = out / "compare.rrd"
    assert rrd.stat().st_size > 0
    rerun = _rerun_binary()
    if rerun is None:
        pytest.skip("rerun CLI not installed")
    verify = subprocess.run([rerun, "rrd", "verify", str(rrd)], capture_output=True, text=True,
                            timeout=300)
    assert verify.returncode == 0, verify.stdout + verify.stderr


@pytest.mark.parametrize("name", CONTROLLERS.names())
def test_hdsim_run_every_controller(tmp_path, capsys, name):
    """``hdsim run``'s main in this process (its kernels loaded once for all controllers);
    the command as a child process: test_missing_viewer_neither_hangs_nor_loses_the_file."""
    out = tmp_path / name
    proc = _main(capsys, "hdsim", "run", "--controller", name, "--duration", "0.5",
                 "--out", str(out), "--rerun", "off")
    assert proc.returncode == 0, proc.stderr   # 1 would be: the run diverged
    _check_run_folder(out)
    assert (out / "config.yaml").exists()


@pytest.mark.slow
def test_bench_scripts_run():
    """The benchmarks run (their timings live in docs/PERFORMANCE.md, not in tests)."""
    for args in (["bench/bench_controllers.py", "--repeats", "1", "--samples", "20"],
                 ["bench/bench_run.py", "--duration", "0.2", "--methods", "pi", "--repeats", "1"],
                 ["bench/bench_sample.py", "--samples", "200", "--repeats", "1", "--methods", "pi"],
                 ["bench/bench_compare.py", "--repeats", "1", "--cold-repeats", "1",
                  "--duration", "0.2", "--rerun", "off"],
                 ["bench/bench_workers.py", "--repeats", "1", "--duration", "0.1"],
                 ["bench/bench_python.py", "--repeats", "1", "--duration", "0.2"],
                 ["bench/bench_node_cost.py", "--samples", "20", "--repeats", "1"]):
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


def test_a_viewer_address_that_accepts_and_never_answers_neither_hangs_nor_loses_the_file(tmp_path):
    """A socket that accepts and never speaks at --rerun connect=URL: the recording's flush
    waited for it for ever ("Flushing the gRPC stream has taken over 10.0s seconds; will keep
    waiting"). Now refused as a viewer in one line, the recording to its file."""
    import socket
    import threading

    server = socket.create_server(("127.0.0.1", 0))
    accepted = []                                   # held open, never answered

    def serve() -> None:
        try:
            while True:
                accepted.append(server.accept())
        except OSError:                             # closed at the end
            pass

    threading.Thread(target=serve, daemon=True).start()
    url = f"rerun+http://127.0.0.1:{server.getsockname()[1]}/proxy"
    out = tmp_path / "run"
    try:
        proc = subprocess.run([sys.executable, "-m", "hdsim", "run", "--controller", "pi",
                               "--duration", "0.3", "--out", str(out), "--rerun", f"connect={url}"],
                              capture_output=True, text=True, cwd=REPO_ROOT, timeout=120)
    finally:
        server.close()
    assert proc.returncode == 0, proc.stderr
    assert f"rerun: {url} accepts connections but gives no gRPC answer" in proc.stdout
    assert (out / "run.rrd").stat().st_size > 0


def test_a_rerun_server_answers_as_a_viewer(tmp_path):
    """The check above passes a real Rerun gRPC server (``rerun --serve-grpc``)."""
    import socket
    import time

    from hdsim.viz.viewer_process import answers_grpc, listening

    binary = _rerun_binary()
    if binary is None:
        pytest.skip("no rerun binary")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    url = f"rerun+http://127.0.0.1:{port}/proxy"
    server = subprocess.Popen([binary, "--serve-grpc", "--port", str(port)], start_new_session=True,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        assert listening(url, 30.0)
        assert answers_grpc(url, 5.0)
    finally:                                   # the wrapper and the binary it starts
        os.killpg(server.pid, signal.SIGKILL)
        server.wait(timeout=30)
    time.sleep(0.1)
    assert not answers_grpc(url, 1.0)          # gone: no answer


def test_a_diverged_run_stops_says_why_and_keeps_its_series(tmp_path):
    """A loop gap past tolerance stops the run at once; the files keep the samples so far
    and say diverged; the compare marks it in its table instead of averaging it in."""
    cfg = tmp_path / "strict.yaml"
    cfg.write_text("sim:\n  max_loop_gap: 1.0e-12\n")
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "hdsim", "run", "--controller", "pi",
                           "--duration", "1", "--config", str(cfg), "--out", str(out),
                           "--rerun", "off"], capture_output=True, text=True, cwd=REPO_ROOT,
                          timeout=120)
    assert proc.returncode == 1 and "diverged: t = " in proc.stdout and "loop gap" in proc.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["diverged"] and "loop gap" in summary["diverged_reason"]
    n = pq.read_table(out / "timeseries.parquet").num_rows
    assert 0 < n < 2 * 1000
    cmp_cfg = tmp_path / "cmp.yaml"
    cmp_cfg.write_text("compare:\n  methods: [pi]\nsim:\n  max_loop_gap: 1.0e-12\n")
    proc = subprocess.run([sys.executable, "-m", "experiments.compare", "--config", str(cmp_cfg),
                           "--duration", "1", "--out", str(tmp_path / "cmp"), "--rerun", "off"],
                          capture_output=True, text=True, cwd=REPO_ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "| 1 of 1 (seed 0) |" in proc.stdout and "- pi seed 0: t = " in proc.stdout
    assert "loop gap" in proc.stdout


def test_compare_gives_the_same_numbers_for_any_worker_count(tmp_path, capsys):
    """One worker: the compare's main in this process, its runs in it too; two: a child
    process with its own cluster."""
    args = ["--duration", "0.5", "--methods", "pi,fuzzy-wavelet", "--rerun", "off"]
    assert _main(capsys, "experiments.compare", *args, "--workers", "1",
                 "--out", str(tmp_path / "w1")).returncode == 0
    subprocess.run([sys.executable, "-m", "experiments.compare", *args, "--workers", "2",
                    "--out", str(tmp_path / "w2")], check=True, capture_output=True,
                   cwd=REPO_ROOT, timeout=300)
    assert (tmp_path / "w1" / "compare.csv").read_text() == (tmp_path / "w2" / "compare.csv").read_text()


@pytest.mark.parametrize("sig", ["SIGTERM", "SIGINT"])
def test_interrupted_compare_keeps_finished_runs_whole(tmp_path, sig):
    import signal
    import time

    out = tmp_path / "cmp"
    proc = subprocess.Popen([sys.executable, "-m", "experiments.compare", "--duration", "3",
                             "--out", str(out), "--rerun", "off", "--workers", "2"],
                            cwd=REPO_ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=default_sigint)
    deadline = time.monotonic() + 240
    while not list(out.glob("runs/*/seed0/summary.json")) and time.monotonic() < deadline:
        time.sleep(0.1)
    t0 = time.monotonic()
    proc.send_signal(getattr(signal, sig))
    _, err = proc.communicate(timeout=240)
    assert proc.returncode == 130, err
    assert time.monotonic() - t0 < STOP_S, err        # the workers killed, not closed (issue 26)
    assert "interrupted" in err
    finished = list(out.glob("runs/*/seed0"))
    assert finished
    for folder in finished:
        assert {p.name for p in folder.iterdir()} == {"timeseries.parquet", "events.parquet",
                                                      "summary.json"}
        _check_run_folder(folder)
    assert not [p for p in out.rglob("*") if p.name.endswith(".hdsim-tmp")]
    assert not (out / "compare.csv").exists()
