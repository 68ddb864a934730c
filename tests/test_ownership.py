"""What a command may write, truncate and remove (issue 33, Serious 2 and 3 and the folders a
refused command made): only files it wrote itself, of its own kind; never another command's
results; never through a symlink it did not make; nothing left behind by a refusal."""

import errno
import fcntl
import json
import os
from contextlib import contextmanager
from pathlib import Path

import pytest

from hdsim.cli import UsageError, out_lock
from hdsim.config import load_config
from hdsim.sim import batch
from hdsim.sim.io import RESULTS_RECORD, atomic_write

RUN = ["--controller", "pi", "--duration", "0.1", "--rerun", "off"]


def _main(capsys, module, *args):
    """``python -m module args`` in this process: (exit code, stderr)."""
    import importlib

    capsys.readouterr()
    code = importlib.import_module(module).main(list(args))
    return code, capsys.readouterr().err


def _one_line_exit_2(code, err, *words):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error:"), err
    for w in words:
        assert w in lines[0], lines[0]


def _files(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file())


@pytest.fixture
def compare_out(tmp_path, capsys):
    out = tmp_path / "c"
    code, err = _main(capsys, "experiments.compare", "--duration", "0.1", "--methods", "pi",
                      "--workers", "1", "--rerun", "off", "--out", str(out))
    assert code == 0, err
    return out


def test_a_run_into_a_compares_folder_is_refused_and_removes_nothing(compare_out, capsys):
    before = {f: (compare_out / f).read_bytes() for f in _files(compare_out) if f != ".lock"}
    assert "compare.csv" in before and "runs/pi/seed0/summary.json" in before
    code, err = _main(capsys, "hdsim.__main__", "run", *RUN, "--out", str(compare_out))
    _one_line_exit_2(code, err, str(compare_out), "a compare's results")
    after = {f: (compare_out / f).read_bytes() for f in _files(compare_out) if f != ".lock"}
    assert after == before


def test_a_run_into_a_folder_inside_a_compares_results_is_refused(compare_out, capsys):
    seed0 = compare_out / "runs" / "pi" / "seed0"
    before = {f: (seed0 / f).read_bytes() for f in _files(seed0)}
    code, err = _main(capsys, "hdsim.__main__", "run", *RUN, "--out", str(seed0))
    _one_line_exit_2(code, err, str(seed0), f"inside {compare_out}")
    assert {f: (seed0 / f).read_bytes() for f in _files(seed0)} == before


def test_a_compare_into_a_runs_folder_is_refused(tmp_path, capsys):
    out = tmp_path / "r"
    code, err = _main(capsys, "hdsim.__main__", "run", *RUN, "--out", str(out))
    assert code == 0, err
    before = _files(out)
    code, err = _main(capsys, "experiments.compare", "--duration", "0.1", "--methods", "pi",
                      "--workers", "1", "--rerun", "off", "--out", str(out))
    _one_line_exit_2(code, err, "an hdsim run's results")
    assert _files(out) == before


def test_a_folder_of_another_commands_lock_and_record_alone_is_taken_over(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (out / RESULTS_RECORD).write_text(json.dumps({"kind": "a compare", "files": []}))
    code, err = _main(capsys, "hdsim.__main__", "run", *RUN, "--out", str(out))
    assert code == 0, err
    assert json.loads((out / RESULTS_RECORD).read_text())["kind"] == "an hdsim run"


def test_a_stopped_batch_has_recorded_every_run_file_before_writing_it(tmp_path, capsys):
    """A compare stopped by a signal: the files of its runs are in its record already, so
    the next compare of other methods removes them."""
    out = tmp_path / "o"
    config = load_config(sim={"duration": 0.05})
    jobs = [batch.Job(config, m, out / "runs" / m / "seed0") for m in ("pi", "pid")]
    with out_lock(out, "a compare", ()):
        def stop(i, result):
            raise KeyboardInterrupt

        with pytest.raises(KeyboardInterrupt):
            batch.run_jobs(jobs, out / "cache", "test", on_result=stop)
    recorded = json.loads((out / RESULTS_RECORD).read_text())["files"]
    assert {f"runs/{m}/seed0/{n}" for m in ("pi", "pid") for n in batch.RUN_FILES} <= set(recorded)
    assert (out / "runs" / "pi" / "seed0" / "summary.json").exists()


def test_a_lock_that_is_a_symlink_is_refused_and_its_target_kept(tmp_path, capsys):
    target = tmp_path / "anything.txt"
    target.write_text("the user's own file\n")
    out = tmp_path / "o"
    out.mkdir()
    (out / ".lock").symlink_to(target)
    code, err = _main(capsys, "hdsim.__main__", "run", *RUN, "--out", str(out))
    _one_line_exit_2(code, err, ".lock", "symbolic link")
    assert target.read_text() == "the user's own file\n"
    assert sorted(os.listdir(out)) == [".lock"]


def test_a_dangling_lock_symlink_creates_nothing(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / ".lock").symlink_to(tmp_path / "made_through_the_link")
    with pytest.raises(UsageError, match="symbolic link"), out_lock(out, "a test", ()):
        pass
    assert not (tmp_path / "made_through_the_link").exists()


def test_a_study_journal_that_is_a_symlink_is_refused(tmp_path):
    from hdsim.study.calibrate import check_journal

    target = tmp_path / "elsewhere.log"
    target.write_text("")
    (tmp_path / "study.log").symlink_to(target)
    with pytest.raises(UsageError, match="symbolic link"):
        check_journal(tmp_path / "study.log")


@contextmanager
def _held(folder):
    """``folder``'s lock held, as a running compare holds it (flock: per open file, so this
    process may take it too)."""
    folder.mkdir()
    with (folder / ".lock").open("a+") as f:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        f.write("a compare (pid 1)\n")
        f.flush()
        yield


def test_a_command_refused_by_the_lock_leaves_no_folder_it_made(tmp_path, capsys):
    held = tmp_path / "two"
    with _held(held):
        code, err = _main(capsys, "hdsim.__main__", "run", *RUN,
                          "--out", str(tmp_path / "x" / ".." / "two"))
        _one_line_exit_2(code, err, "in use by a compare (pid 1)")
    assert sorted(os.listdir(tmp_path)) == ["two"]
    assert sorted(os.listdir(held)) == [".lock"]


def test_a_write_that_fails_leaves_no_folder_it_made(tmp_path):
    def full(path):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    kept = tmp_path / "runs"
    kept.mkdir()
    with pytest.raises(OSError, match="No space left"):
        atomic_write(kept / "pi" / "seed0" / "summary.json", full)
    assert kept.is_dir() and not any(kept.iterdir())


@pytest.mark.parametrize("command", ["run", "compare"])
def test_a_file_of_the_users_where_results_go_is_refused_and_kept(tmp_path, capsys, command):
    """``hdsim run --out`` a folder holding the user's own summary.json replaced it and exited
    0; a compare did so to a compare.csv: a file no record lists is never replaced."""
    out = tmp_path / "mine"
    out.mkdir()
    name = {"run": "summary.json", "compare": "compare.csv"}[command]
    (out / name).write_text("the user's own\n")
    args = RUN if command == "run" else ["--duration", "0.1", "--methods", "pi", "--workers",
                                         "1", "--rerun", "off"]
    module = "hdsim.__main__" if command == "run" else "experiments.compare"
    code, err = _main(capsys, module, *([command] if command == "run" else []), *args,
                      "--out", str(out))
    _one_line_exit_2(code, err, str(out), f"a {name} that hdsim did not write there")
    assert (out / name).read_text() == "the user's own\n"
    assert not list(out.glob("*.parquet")) and not (out / "runs").exists()
    assert _files(out) == [name]                # refused under the lock, before its claim


# every command that writes an --out: its command line (the out appended) and one file it writes
SWEEP_GRID = "sweep:\n  methods: [pi]\n  grid: {sim.seed: [0]}\nsim:\n  duration: 0.1\n"
EVERY_COMMAND = {
    "run": (["hdsim.__main__", "run", *RUN], "summary.json"),
    "compare": (["experiments.compare", "--duration", "0.1", "--methods", "pi", "--workers", "1",
                 "--rerun", "off"], "compare.md"),
    "sweep": (["experiments.sweep", "--grid", "{grid}", "--workers", "1"], "sweep.csv"),
    "faults": (["experiments.faults", "--duration", "0.1", "--methods", "pi", "--workers", "1"],
               "faults.csv"),
    "beyond": (["experiments.beyond", "--duration", "0.1", "--workers", "1"], "beyond.md"),
    "sensitivity": (["experiments.sensitivity", "--duration", "0.1", "--workers", "1"], "morris.csv"),
    "calibrate": (["experiments.calibrate", "--duration", "0.1", "--trials", "1", "--workers", "1"],
                  "best.yaml"),
    "identify": (["experiments.identify"], "identify.json"),
    "trace-structure": (["hdsim.__main__", "trace-structure", "--method", "fuzzy-rbf",
                         "--duration", "0.1"], "trace_fuzzy-rbf_seed0_motor1.png"),
}


def _command(tmp_path, command):
    (tmp_path / "grid.yaml").write_text(SWEEP_GRID)
    argv, written = EVERY_COMMAND[command]
    return [a.format(grid=tmp_path / "grid.yaml") for a in argv], written


@pytest.mark.parametrize("command", EVERY_COMMAND)
def test_every_command_refuses_to_replace_a_file_of_the_users(tmp_path, capsys, command):
    """Only run and compare refused a file no record lists where their results go: sweep,
    faults, beyond, sensitivity and calibrate replaced the user's sweep.csv (…) and identify
    and trace-structure took no lock at all. One path now (cli.out_lock's ``files``)."""
    argv, written = _command(tmp_path, command)
    out = tmp_path / "mine"
    out.mkdir()
    (out / written).write_text("the user's own\n")
    code, err = _main(capsys, *argv, "--out", str(out))
    _one_line_exit_2(code, err, str(out), f"a {written} that hdsim did not write there")
    assert (out / written).read_text() == "the user's own\n"
    assert _files(out) == [written]                   # refused before its claim: nothing made


@pytest.mark.parametrize("command", EVERY_COMMAND)
def test_every_command_refuses_a_folder_of_another_commands_results(tmp_path, capsys, command):
    argv, _ = _command(tmp_path, command)
    out = tmp_path / "theirs"
    out.mkdir()
    other = "a sweep" if command == "compare" else "a compare"
    (out / "table.csv").write_text("hours of work\n")
    (out / RESULTS_RECORD).write_text(json.dumps({"kind": other, "files": ["table.csv"]}))
    before = {f: (out / f).read_bytes() for f in _files(out)}
    code, err = _main(capsys, *argv, "--out", str(out))
    _one_line_exit_2(code, err, str(out), f"holds {other}'s results")
    assert {f: (out / f).read_bytes() for f in _files(out)} == before


def _places(tmp_path, results):
    """(an --out in a folder of hdsim's own, what the one line says) by name."""
    import sysconfig

    from hdsim import PACKAGE, REPO_ROOT
    from hdsim.kernel_cache import cache_roots

    kernels = Path(os.environ.get("NUMBA_CACHE_DIR") or cache_roots(REPO_ROOT)[0])
    (tmp_path / "link").symlink_to(PACKAGE)
    places = {"root": (Path("/"), "top of the file system"),
              "root by ..": (tmp_path / ".." / ".." / ".." / ".." / ".." / "..", "top of the file system"),
              "package": (PACKAGE / "new_out", "hdsim's package"),
              "package through a symlink": (tmp_path / "link" / "new_out", "hdsim's package"),
              "site-packages": (Path(sysconfig.get_paths()["purelib"]) / "new_out", "installed packages"),
              "kernel cache": (kernels / "new_out", "compiled kernels' cache"),
              "run cache": (results / "cache", "run cache"),
              "run cache entry": (results / "cache" / "new_out", "run cache"),
              "beside the results' figures": (results / "figures" / "new_out", f"inside {results}")}
    if REPO_ROOT is not None:
        places |= {"checkout": (REPO_ROOT, "top of hdsim's checkout"),
                   "source": (REPO_ROOT / "src" / "new_out", "checkout's source"),
                   "docs": (REPO_ROOT / "docs" / "new_out", "checkout's source"),
                   "experiments": (REPO_ROOT / "experiments" / "new_out", "checkout's source")}
    return places


PLACES = ["root", "root by ..", "package", "package through a symlink", "site-packages",
          "kernel cache", "run cache", "run cache entry", "beside the results' figures", "checkout",
          "source", "docs", "experiments"]


@pytest.mark.parametrize("place", PLACES)
def test_an_out_in_hdsims_own_folders_is_refused_and_nothing_made(tmp_path, capsys, place):
    """``--out /``, into the source, the installed package, a run cache or the kernel cache
    were accepted (a run wrote its parquet files into src/hdsim/)."""
    results = tmp_path / "c"                         # a compare's folder, as far as the check goes
    (results / "cache").mkdir(parents=True)
    (results / "figures").mkdir()
    (results / "figures" / "e.png").write_bytes(b"")
    (results / RESULTS_RECORD).write_text(json.dumps({"kind": "a compare", "files": ["figures/e.png"]}))
    places = _places(tmp_path, results)
    if place not in places:
        pytest.skip("hdsim runs from an installed package: no checkout")
    out, words = places[place]
    existed = os.path.lexists(out)
    cache_before = _files(results)
    code, err = _main(capsys, "hdsim.__main__", "run", *RUN, "--out", str(out))
    _one_line_exit_2(code, err, f"--out: {out} ", words)
    assert os.path.lexists(out) == existed
    assert _files(results) == cache_before


@pytest.mark.parametrize("command", EVERY_COMMAND)
def test_every_command_refuses_an_out_at_the_top_of_the_file_system(tmp_path, capsys, command):
    argv, _ = _command(tmp_path, command)
    before = sorted(os.listdir("/"))
    code, err = _main(capsys, *argv, "--out", "/")
    _one_line_exit_2(code, err, "--out: / is the top of the file system")
    assert sorted(os.listdir("/")) == before


def test_the_checkouts_folders_are_those_git_keeps():
    import subprocess

    from hdsim import REPO_ROOT
    from hdsim.cli import CHECKOUT_FOLDERS

    if REPO_ROOT is None or not (REPO_ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    tracked = subprocess.run(["git", "ls-files"], cwd=REPO_ROOT, capture_output=True, text=True,
                             check=True).stdout.split("\n")
    folders = {name.split("/")[0] for name in tracked if "/" in name}
    assert set(CHECKOUT_FOLDERS) == folders | {".git"}


@pytest.fixture
def read_only(tmp_path):
    """A folder no process of this user may write in: immutable (chattr +i) for root, whom
    permissions do not stop, else without write permission."""
    import shutil
    import subprocess

    folder = tmp_path / "ro"
    folder.mkdir()
    (folder / "kept.txt").write_text("the user's\n")
    root = os.geteuid() == 0
    if root and (not shutil.which("chattr")
                 or subprocess.run(["chattr", "+i", str(folder)], capture_output=True).returncode):
        pytest.skip("root, and no chattr +i here")
    if not root:
        folder.chmod(0o555)
    yield folder
    if root:
        subprocess.run(["chattr", "-i", str(folder)], check=True)
    else:
        folder.chmod(0o755)


@pytest.mark.parametrize("command", EVERY_COMMAND)
def test_every_command_refuses_a_read_only_out_in_one_line(tmp_path, capsys, read_only, command):
    argv, _ = _command(tmp_path, command)
    for out in (read_only, read_only / "new"):
        code, err = _main(capsys, *argv, "--out", str(out))
        _one_line_exit_2(code, err, f"--out: {out} is not writable ({read_only} is read-only)")
    assert sorted(os.listdir(read_only)) == ["kept.txt"]


def test_two_different_commands_racing_on_one_folder_one_runs_the_other_says_why(tmp_path):
    """An hdsim run and a faults experiment started at once into one folder: one takes it,
    the other stops in one line (the folder in use, or holding the first's results), and
    the folder holds the winner's files alone."""
    import subprocess
    import sys

    from hdsim import REPO_ROOT

    out = tmp_path / "shared"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).parents[1] / "src"),
                                                         str(REPO_ROOT or "")])}
    argv = {"run": ["-m", "hdsim", "run", "--controller", "pi", "--duration", "0.2", "--rerun", "off"],
            "faults": ["-m", "experiments.faults", "--methods", "pi", "--duration", "0.2",
                       "--workers", "1"]}
    procs = {name: subprocess.Popen([sys.executable, *a, "--out", str(out)], cwd=tmp_path, env=env,
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for name, a in argv.items()}
    done = {name: (p.wait(timeout=600), p.communicate()[1]) for name, p in procs.items()}
    winners = [name for name, (code, _) in done.items() if code == 0]
    assert len(winners) == 1, done
    loser = "faults" if winners == ["run"] else "run"
    code, err = done[loser]
    _one_line_exit_2(code, err)
    assert "is in use by" in err or "'s results, which" in err, err
    kind = {"run": "an hdsim run", "faults": "a faults experiment"}[winners[0]]
    assert json.loads((out / RESULTS_RECORD).read_text())["kind"] == kind
    mine, theirs = ("summary.json", "faults.csv") if winners == ["run"] else ("faults.csv", "summary.json")
    assert (out / mine).is_file() and not (out / theirs).exists()


def test_a_record_that_is_a_fifo_is_refused_not_waited_on(tmp_path, capsys, bounded):
    """A FIFO named .hdsim-results.json: every command blocked on it for ever, waiting for a
    writer (as one in a folder above ``--out`` did)."""
    out = tmp_path / "o"
    out.mkdir()
    os.mkfifo(out / RESULTS_RECORD)
    (tmp_path / "above").mkdir()
    os.mkfifo(tmp_path / "above" / RESULTS_RECORD)
    code, err = _main(capsys, "hdsim.__main__", "run", *RUN, "--out", str(out))
    _one_line_exit_2(code, err, f"{out / RESULTS_RECORD}: is a FIFO, not a regular file")
    assert sorted(os.listdir(out)) == [RESULTS_RECORD]
    code, err = _main(capsys, "hdsim.__main__", "run", *RUN, "--out", str(tmp_path / "above" / "r"))
    assert code == 0, err


@pytest.mark.parametrize("command", EVERY_COMMAND)
def test_every_command_stops_at_a_folder_another_holds(tmp_path, capsys, command):
    """The lock, for every command (sensitivity took none; identify, trace-structure none)."""
    argv, _ = _command(tmp_path, command)
    held = tmp_path / "held"
    with _held(held):
        code, err = _main(capsys, *argv, "--out", str(held))
    _one_line_exit_2(code, err, f"--out: {held} is in use by a compare (pid 1)")
    assert sorted(os.listdir(held)) == [".lock"]


def test_a_compare_stopped_part_way_leaves_no_table_of_the_runs_before(compare_out, capsys,
                                                                       monkeypatch):
    """A compare into an earlier compare's folder that is stopped before its table: the old
    table, verdict and summary figures (of other runs) are gone, its runs' files and the
    user's own file among the figures stay."""
    from hdsim.study import compare

    mine = compare_out / "figures" / "mine.png"
    mine.write_bytes(b"the user's own figure")
    old = set(_files(compare_out))
    assert {"compare.md", "verdict.json", "figures/tracking_error.png"} <= old

    def stopped(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(batch, "run_jobs", stopped)
    with pytest.raises(KeyboardInterrupt):
        compare.compare(load_config(sim={"duration": 0.2}), ["pi"], 1, compare_out, "off",
                        None, 1)
    left = set(_files(compare_out))
    assert not left & set(compare.summary_files())
    assert "runs/pi/seed0/summary.json" in left and mine.read_bytes() == b"the user's own figure"
