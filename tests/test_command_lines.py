"""Bad command lines, unwritable outputs, a full disk, Ctrl-C and a second experiment into
the same out (reliability, issue 14)."""

import fcntl
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import default_sigint
from reliability_helpers import _main, _one_line_exit_2

from hdsim import REPO_ROOT
from hdsim.cli import UsageError, check_writable
from hdsim.config import Config
from hdsim.params import overlay
from hdsim.sim.simulator import simulate

# -- command lines -------------------------------------------------------------------------

ENTRY_POINTS = {
    "run": ["hdsim", "run", "--controller", "pi", "--duration", "0.1"],
    "compare": ["experiments.compare", "--duration", "0.1", "--methods", "pi"],
    "faults": ["experiments.faults", "--duration", "0.1", "--methods", "pi"],
}


@pytest.mark.parametrize("entry", [*ENTRY_POINTS, "sweep"])
def test_out_under_a_regular_file_is_refused_before_simulating(tmp_path, capsys, entry):
    blocker = tmp_path / "file"
    blocker.write_text("")
    if entry == "sweep":
        grid = tmp_path / "g.yaml"
        grid.write_text("sweep:\n  methods: [pi-loopshaped]\n  grid:\n"
                        "    pi_loopshaped.phase_margin_deg: [45.0]\n"
                        "sim:\n  duration: 0.1\n")
        args = ["experiments.sweep", "--grid", str(grid)]
    else:
        args = ENTRY_POINTS[entry]
    proc = _main(capsys, *args, "--out", str(blocker / "sub" / "out"))
    _one_line_exit_2(proc, "--out", "is a file")


def test_a_read_only_out_is_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(os, "access", lambda path, mode: False)  # as on a read-only mount
    with pytest.raises(UsageError, match="not writable"):
        check_writable(tmp_path / "new" / "out")


def _out(tmp_path, case: str) -> tuple[Path, str]:
    """An --out that cannot be made, and what the error says."""
    if case == "proc":
        return Path("/proc/hdsim/out"), "cannot be made (No such file or directory in /proc)"
    if case == "loop":
        (tmp_path / "loop").symlink_to(tmp_path / "loop")
        return tmp_path / "loop" / "out", "Too many levels of symbolic links"
    if case == "long":
        return tmp_path / ("n" * 300) / "out", "File name too long"
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / "cache").write_text("")                       # a file where a folder goes
    return tmp_path / "o", "cannot be a folder"


@pytest.mark.parametrize(("case", "entry"), [(c, e) for c in ("proc", "loop", "long", "cache")
                                             for e in ("run", "compare")
                                             if (c, e) != ("cache", "run")])   # a run has no cache
def test_an_out_that_cannot_be_made_is_one_line(tmp_path, capsys, case, entry):
    if case == "proc" and not Path("/proc/self").exists():
        pytest.skip("no /proc")
    out, words = _out(tmp_path, case)
    before = sorted(tmp_path.rglob("*"))
    proc = _main(capsys, *ENTRY_POINTS[entry], "--rerun", "off", "--out", str(out))
    _one_line_exit_2(proc, "--out", words)
    assert sorted(tmp_path.rglob("*")) == before


def test_a_full_disk_is_refused_before_simulating(tmp_path, capsys, monkeypatch):
    import errno
    import tempfile

    def full(**kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), kwargs["dir"])

    monkeypatch.setattr(tempfile, "mkdtemp", full)
    proc = _main(capsys, *ENTRY_POINTS["run"], "--rerun", "off", "--out", str(tmp_path / "o"))
    _one_line_exit_2(proc, "--out", "cannot be made (No space left on device")


def test_a_disk_full_while_writing_is_one_line_and_leaves_no_temporary(tmp_path, capsys, monkeypatch):
    """pyarrow's OSError names no file: the error names the file being written."""
    import errno

    from hdsim.sim import io

    def full(table, where, **kwargs):
        raise OSError(errno.ENOSPC, "Error writing bytes to file. Detail: [errno 28] No space left on device")

    monkeypatch.setattr(io.pq, "write_table", full)
    out = tmp_path / "o"
    proc = _main(capsys, *ENTRY_POINTS["run"], "--rerun", "off", "--out", str(out))
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip() and not ln.startswith("simulating")]
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert lines[0] == f"error: {out / 'timeseries.parquet'}: No space left on device"
    assert not list(out.glob(".*.tmp"))


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:1", "not-an-address"])
@pytest.mark.parametrize("module", ["experiments.compare", "experiments.sweep"])
def test_a_bad_scheduler_is_one_line_naming_it(tmp_path, capsys, address, module):
    grid = tmp_path / "g.yaml"
    grid.write_text("sweep:\n  methods: [pi-loopshaped]\n  grid:\n"
                       "    pi_loopshaped.phase_margin_deg: [45.0]\n")
    args = ["--grid", str(grid)] if module.endswith("sweep") else ["--methods", "pi"]
    proc = _main(capsys, module, *args, "--duration", "0.1", "--scheduler", address,
                 "--out", str(tmp_path / "o"))
    _one_line_exit_2(proc, address)
    assert not list((tmp_path / "o").glob("runs")) and not (tmp_path / "o" / "cache").exists()


@pytest.mark.parametrize("args, words", [
    (["experiments.compare", "--workers", "0"], ["--workers"]),
    (["experiments.faults", "--workers", "0"], ["--workers"]),
    (["experiments.compare", "--methods", "pi,pi"], ["--methods", "pi", "more than once"]),
    (["experiments.faults", "--methods", ""], ["--methods"]),
    (["experiments.faults", "--methods", " , "], ["--methods"]),
    (["hdsim", "run", "--controller", "pi", "--duration", "0.0005"],
     ["sim.duration", "shorter than one control step"]),
    (["experiments.compare", "--duration", "0.0002"], ["shorter than one control step"]),
])
def test_bad_options_are_one_line_errors(tmp_path, capsys, args, words):
    proc = _main(capsys, *args, "--out", str(tmp_path / "o"))
    _one_line_exit_2(proc, *words)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("entry", ["compare", "run"])
def test_a_second_experiment_into_the_same_out_says_so(tmp_path, capsys, entry):
    out = tmp_path / "o"
    out.mkdir()
    with (out / ".lock").open("a+") as f:                    # as a running compare holds it
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        f.write("a compare (pid 1)\n")
        f.flush()                                  # flock: per open file, so this process may take it too
        proc = _main(capsys, *ENTRY_POINTS[entry], "--rerun", "off", "--out", str(out))
    _one_line_exit_2(proc, "in use by a compare (pid 1)")
    assert sorted(p.name for p in out.iterdir()) == [".lock"]


def test_a_run_removes_the_temporaries_a_killed_run_left(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    stale = out / ".timeseries.parquet.k1ll3d.hdsim-tmp"
    stale.write_bytes(b"PAR1")
    assert _main(capsys, *ENTRY_POINTS["run"], "--rerun", "off", "--out", str(out)).returncode == 0
    assert not stale.exists() and (out / "timeseries.parquet").is_file()


def test_ctrl_c_during_a_run_keeps_what_was_simulated(tmp_path):
    out = tmp_path / "o"
    proc = subprocess.Popen([sys.executable, "-m", "hdsim", "run", "--controller", "fuzzy-wavelet",
                             "--duration", "600", "--rerun", "off", "--out", str(out)],
                            cwd=REPO_ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=default_sigint)
    try:
        assert proc.stderr.readline().startswith("simulating")   # the loop is under way
        import time
        time.sleep(2.0)
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, stderr
    assert "interrupted at t =" in stdout and "Traceback" not in stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True and 0 < summary["duration_s"] < 600
    import pyarrow.parquet as pq
    rows = pq.read_metadata(out / "timeseries.parquet").num_rows
    assert rows == 2 * round(summary["duration_s"] / 0.001)


def test_a_compare_stopped_after_a_run_leaves_the_last_recording_whole(tmp_path, capsys,
                                                                        monkeypatch):
    """The recording takes each run as it comes back, in a temporary file that becomes
    compare.rrd only once every run is in it: Ctrl-C after the first run leaves no half
    recording and no temporary (and not the last compare's, whose runs the new ones
    replaced: test_ownership); a finished compare writes a new one."""
    import hdsim.study.compare as compare
    import hdsim.viz.recording as recording

    out = tmp_path / "o"
    out.mkdir()
    (out / "compare.rrd").write_bytes(b"the last compare's recording")
    (out / ".hdsim-results.json").write_text('{"kind": "a compare", "files": ["compare.rrd"]}')
    (out / ".compare.rrd.k1ll3d.hdsim-tmp").write_bytes(b"a killed compare's")
    logged, real_log = [], recording.log_run

    def log_then_stop(rec, run, method, thesis):
        real_log(rec, run, method, thesis)
        logged.append(method)
        monkeypatch.setattr(compare, "signalled", lambda: True)   # a Ctrl-C after it

    monkeypatch.setattr(recording, "log_run", log_then_stop)
    args = ["--duration", "0.1", "--methods", "pi,fuzzy-wavelet", "--workers", "1",
            "--rerun", "save", "--out", str(out)]
    assert _main(capsys, "experiments.compare", *args).returncode == 130
    assert logged == ["pi"]
    assert not (out / "compare.rrd").exists() and not list(out.glob(".*.hdsim-tmp"))
    monkeypatch.undo()
    assert _main(capsys, "experiments.compare", *args).returncode == 0
    assert (out / "compare.rrd").stat().st_size > 1000 and not list(out.glob(".*.hdsim-tmp"))


def test_results_do_not_depend_on_how_the_loop_is_cut():
    config = overlay(Config(), {"sim": {"duration": 0.4}})
    whole = simulate(config, "fuzzy-wavelet")
    cut = simulate(config, "fuzzy-wavelet", chunk_s=0.037)
    for name, values in whole.series.items():
        assert np.array_equal(values, cut.series[name]), name
    assert whole.events == cut.events and not cut.interrupted
    asked = []
    stopped = simulate(config, "fuzzy-wavelet", stop=lambda: asked.append(1) or len(asked) > 3,
                       chunk_s=0.037)
    assert stopped.interrupted and len(stopped.t_s) == 3 * round(0.037 / 0.001)
    assert np.array_equal(stopped.series["e_counts"], whole.series["e_counts"][: len(stopped.t_s)])


def test_main_guard_takes_sigint_unless_it_was_ignored():
    """SIGINT (where not ignored, as under nohup) and SIGTERM raise KeyboardInterrupt and
    are remembered (``signalled``), so a Ctrl-C lost in a finalizer, or turned into another
    error by numba stopped mid-compile, still ends as an interrupt (exit code 130)."""
    from hdsim import cli, signals

    seen = []
    term, intr = signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)
    for before in (signal.SIG_IGN, signal.default_int_handler):
        old = signal.signal(signal.SIGINT, before)
        try:
            cli.main_guard(lambda: seen.append(signal.getsignal(signal.SIGINT)) or 0)
        finally:
            signal.signal(signal.SIGINT, old)
            signal.signal(signal.SIGTERM, term)
    assert seen == [signal.SIG_IGN, signals.interrupt]
    assert cli.main_guard(lambda: signals.interrupt(signal.SIGINT, None)) == 130
    assert signals.signalled()

    def numba_stopped_mid_compile(signalled: bool):
        if signalled:
            try:
                signals.interrupt(signal.SIGINT, None)
            except KeyboardInterrupt:
                pass                                            # lost inside numba's compile
        raise RuntimeError("no compiled object yet")

    assert cli.main_guard(lambda: numba_stopped_mid_compile(True)) == 130   # interrupted
    with pytest.raises(RuntimeError):             # no signal in this call (each starts afresh)
        cli.main_guard(lambda: numba_stopped_mid_compile(False))
    signals._SIGNALLED.clear()
    signal.set_wakeup_fd(-1)
    signal.signal(signal.SIGTERM, term)
    signal.signal(signal.SIGINT, intr)
