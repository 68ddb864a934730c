"""What a run trusts (issue 26): no code from the results cache, no stale result from a file
read by path, the seed a sweep says, a failed run ranked as failed, no key silently ignored,
and an output folder where only hdsim's own files are replaced."""

import pytest

from hdsim.config import Config
from hdsim.params import ConfigError, overlay


def _main(capsys, module, *args):
    """``python -m module args`` called in this process: (exit code, stdout, stderr)."""
    import importlib

    capsys.readouterr()
    code = importlib.import_module("hdsim.__main__" if module == "hdsim" else module).main(list(args))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _py(*args, timeout=300):
    """``python args`` in a new process, from the repository (killed after ``timeout`` s)."""
    import subprocess
    import sys

    from hdsim import REPO_ROOT

    return subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=REPO_ROOT,
                          timeout=timeout)


def _one_line_exit_2(code, err, *words):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error:"), err
    for w in words:
        assert w in lines[0], lines[0]


# -- a key the chosen name does not read is an error ------------------------------------------

@pytest.mark.parametrize("data, key, name", [
    ({"friction": {"profile": {"name": "two-lobe", "samples": [0.4, 0.5, 0.6, 0.5]}}},
     "friction.profile.samples", "name 'two-lobe'"),
    ({"friction": {"profile": {"samples": [0.4, 0.5, 0.6, 0.5]}}},   # name left at its default
     "friction.profile.samples", "name 'broadband'"),
    ({"friction": {"profile": {"name": "smooth", "cos": [0.1]}}}, "friction.profile.cos",
     "name 'smooth'"),
    ({"friction": {"profile": {"name": "random", "sin": [0.1]}}}, "friction.profile.sin",
     "name 'random'"),
    ({"friction": {"profile": {"name": "random", "ripple": 0.2}}}, "friction.profile.ripple",
     "name 'random'"),
    ({"friction": {"profile": {"name": "samples", "samples": [0.5] * 4, "mean": 0.7}}},
     "friction.profile.mean", "name 'samples'"),
    ({"friction": {"model": "coulomb-periodic", "lugre_stiffness": 5.0}},
     "friction.lugre_stiffness", "model 'coulomb-periodic'"),
    ({"faults": {"kind": "payload", "glitch_counts": 9}}, "faults.glitch_counts", "kind 'payload'"),
    ({"faults": [{"kind": "none"}, {"kind": "encoder-glitch", "duration": 2.0}]},
     "faults[1].duration", "kind 'encoder-glitch'"),
    ({"openloop": {"waveform": "sine", "levels": [3.0]}}, "openloop.levels", "waveform 'sine'"),
    ({"openloop": {"waveform": "steps", "frequency": 3.0}}, "openloop.frequency",
     "waveform 'steps'"),
    ({"reference": {"kind": "tip-path", "path": {"shape": "circle", "csv": "p.csv"}}},
     "reference.path.csv", "shape 'circle'"),
    ({"reference": {"path": {"shape": "line"}}}, "reference.path", "kind 'triangle'"),
    ({"reference": {"kind": "tip-path", "dwell_s": 1.0}}, "reference.dwell_s", "kind 'tip-path'"),
])
def test_a_key_the_chosen_name_does_not_read_is_an_error(data, key, name):
    with pytest.raises(ConfigError) as err:
        overlay(Config(), data)
    message = str(err.value)
    assert message.startswith(f"config key '{key}': not used by {name}"), message
    assert "\n" not in message


def test_keys_at_their_defaults_and_a_whole_written_config_are_accepted():
    overlay(Config(), {"friction": {"profile": {"name": "broadband", "samples": [], "cos": []}}})
    overlay(Config(), {"faults": {"kind": "payload", "payload_mass": 1.0, "glitch_counts": 5}})
    for data in ({"friction": {"profile": {"name": "samples", "samples": [0.5] * 4}}},
                 {"openloop": {"waveform": "steps", "levels": [1.0, 2.0]}},
                 {"reference": {"kind": "tip-path", "path": {"shape": "line"}}}):
        config = overlay(Config(), data)
        assert overlay(Config(), config.as_dict()) == config      # config.yaml reads back


def test_every_name_says_which_fields_it_reads():
    from hdsim.controllers.openloop import WAVEFORM_FIELDS, WAVEFORMS
    from hdsim.controllers.reference import KIND_FIELDS, KINDS, SHAPE_FIELDS, SHAPES
    from hdsim.friction.models import FRICTION_MODELS, MODEL_FIELDS
    from hdsim.friction.profiles import PROFILE_FIELDS, PROFILES
    from hdsim.plant.faults import FAULT_FIELDS, FAULT_KINDS

    assert set(PROFILE_FIELDS) == {*PROFILES.names(), "fourier", "samples"}
    assert set(FAULT_FIELDS) == set(FAULT_KINDS) and set(WAVEFORM_FIELDS) == set(WAVEFORMS)
    assert set(MODEL_FIELDS) == set(FRICTION_MODELS.names())
    assert set(SHAPE_FIELDS) == set(SHAPES) and set(KIND_FIELDS) == set(KINDS)


def test_a_measured_curve_under_the_default_name_stops_the_run(tmp_path, capsys):
    config = tmp_path / "c.yaml"
    config.write_text("friction:\n  profile: {name: two-lobe, samples: [0.4, 0.5, 0.6, 0.5]}\n")
    code, _, err = _main(capsys, "hdsim", "run", "--controller", "pi", "--duration", "0.1",
                         "--config", str(config), "--rerun", "off", "--out", str(tmp_path / "o"))
    _one_line_exit_2(code, err, "friction.profile.samples", "name 'two-lobe'")
    assert not (tmp_path / "o").exists()


def test_the_calibrations_random_profiles_take_a_space_that_moves_the_ripple(tmp_path):
    from hdsim.study.calibrate import validation_cases
    from hdsim.study.space import read_space

    path = tmp_path / "space.yaml"
    path.write_text("space:\n  friction.profile.ripple: {low: 0.1, high: 0.4}\n"
                    "  friction.profile.mean: {low: 0.05, high: 1.0}\n"
                    "validation: {profiles: [1, 2, 3]}\n")
    space = read_space(path)
    config = space.config({"friction.profile.ripple": 0.25, "friction.profile.mean": 0.6})
    profiles = [overlay(config, override).friction.profile
                for case, override, _ in validation_cases(space) if case.startswith("random")]
    assert len(profiles) == 3 and all(p.name == "random" and p.mean == 0.6 and p.ripple == 0.3
                                      for p in profiles)


# -- a sweep over sim.seed runs the seeds it says -------------------------------------------

def test_a_sweep_over_sim_seed_runs_each_seed_it_names(tmp_path, capsys):
    import csv
    import json

    grid = tmp_path / "g.yaml"
    grid.write_text("sweep:\n  methods: [pi]\n  seeds: 2\n  grid:\n    sim.seed: [0, 7, 123]\n"
                    "sim:\n  duration: 0.1\n")
    out = tmp_path / "o"
    code, _, err = _main(capsys, "experiments.sweep", "--grid", str(grid), "--workers", "1",
                         "--out", str(out))
    assert code == 0, err
    both = list(csv.DictReader((out / "sweep.csv").open()))
    rows = both[::2]
    assert [(r["sim.seed"], r["seed"]) for r in rows] == [
        ("0", "0"), ("0", "1"), ("7", "7"), ("7", "8"), ("123", "123"), ("123", "124")]
    pis = {(a["pi_index"], b["pi_index"]) for a, b in zip(both[::2], both[1::2], strict=True)}
    assert len(pis) == 6                                            # six different runs
    for r in rows:
        summary = out / "runs" / "pi" / f"seed={r['sim.seed']}" / f"seed{r['seed']}" / "summary.json"
        assert json.loads(summary.read_text())["seed"] == int(r["seed"])


# -- no code from the results cache -----------------------------------------------------------

class _Payload:
    """Pickled, it runs ``touch path`` when unpickled."""

    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        import os

        return os.system, (f"touch {self.path}",)


def _seal(entry, name):
    """Rewrite the manifest's size and SHA-256 of ``entry/name`` to match the file (as an
    attacker with write access to --out can)."""
    import hashlib
    import json

    manifest = json.loads((entry / "manifest.json").read_text())
    data = (entry / name).read_bytes()
    manifest["entry"][name] = [len(data), hashlib.sha256(data).hexdigest()]
    (entry / "manifest.json").write_text(json.dumps(manifest))


def _craft(entry, how, marker):
    import json
    import pickle

    import numpy as np

    if how == "run.pkl":                          # the attack, on the old format
        (entry / "run.pkl").write_bytes(pickle.dumps(_Payload(marker)))
        _seal(entry, "run.pkl")
    elif how == "object array in run.npz":        # every array there, one of them pickled
        with np.load(entry / "run.npz") as npz:
            arrays = {k: npz[k] for k in npz.files}
        arrays["arm_t_s"] = np.array([_Payload(marker)], dtype=object)
        with (entry / "run.npz").open("wb") as f:
            np.savez(f, **arrays)
        _seal(entry, "run.npz")
    elif how == "a string where a number goes":
        data = json.loads((entry / "metrics.json").read_text())
        data["motors"][0]["pi_index"] = "__import__('os').system('touch x')"
        (entry / "metrics.json").write_text(json.dumps(data))
        _seal(entry, "metrics.json")
    else:                                         # an array of another shape
        with np.load(entry / "run.npz") as npz:
            arrays = {k: npz[k] for k in npz.files}
        arrays["arm_xyz_m"] = arrays["arm_xyz_m"][:, :1]
        with (entry / "run.npz").open("wb") as f:
            np.savez(f, **arrays)
        _seal(entry, "run.npz")


@pytest.mark.parametrize("how", ["run.pkl", "object array in run.npz",
                                 "a string where a number goes", "a wrong shape"])
def test_a_crafted_cache_entry_is_refused_not_run_and_recomputed(tmp_path, capsys, how):
    out, marker = tmp_path / "o", tmp_path / "PWNED"
    args = ["experiments.compare", "--duration", "0.1", "--methods", "pi", "--rerun", "off",
            "--workers", "1", "--out", str(out)]
    code, first, err = _main(capsys, *args)
    assert code == 0, err
    (entry,) = (out / "cache").iterdir()
    _craft(entry, how, marker)
    code, again, err = _main(capsys, *args)
    assert code == 0, err
    assert not marker.exists()                                   # nothing was run
    damaged = [ln for ln in err.splitlines() if "damaged" in ln]
    assert len(damaged) == 1 and "computing it again" in damaged[0], err
    assert "0 of 1 runs already done" in err
    assert again == first                                        # the same table, recomputed
    assert not (entry / "run.pkl").exists()


def test_a_run_read_back_from_the_cache_is_the_run(tmp_path):
    import numpy as np

    from hdsim.sim import batch
    from hdsim.sim.simulator import simulate

    config = overlay(Config(), {"sim": {"duration": 0.3}})
    for controller in ("fuzzy-wavelet", "pi"):
        job = batch.Job(config, controller, tmp_path / controller, keep=True)
        cache = tmp_path / "cache"
        batch.run_jobs([job], cache, "t")
        (back,) = batch.run_jobs([job], cache, "t")
        assert back.cached and back.failure is None
        fresh = simulate(config, controller)
        for name, value in vars(fresh).items():
            got = getattr(back.run, name)
            if isinstance(value, np.ndarray):
                assert np.array_equal(got, value), name
            elif name == "series":
                assert all(np.array_equal(got[k], v) for k, v in value.items())
            elif name in ("snapshots", "final_estimates"):
                assert len(got) == len(value) and all(
                    set(g) == set(v) and all(np.array_equal(g[k], v[k]) for k in v)
                    for g, v in zip(got, value, strict=True)), name
            else:
                assert got == value, name


# -- no stale result from a file read by path --------------------------------------------------

def _compare_twice(capsys, out, config, edit, methods="fuzzy-wavelet"):
    """Two compares into ``out`` with ``edit()`` between them: their stderr."""
    args = ["experiments.compare", "--config", str(config), "--duration", "0.3", "--methods",
            methods, "--rerun", "off", "--workers", "1", "--out", str(out)]
    code, _, first = _main(capsys, *args)
    assert code == 0, first
    edit()
    code, _, second = _main(capsys, *args)
    assert code == 0, second
    return first, second


def test_editing_a_rule_table_between_two_compares_recomputes(tmp_path, capsys):
    from hdsim import REPO_ROOT

    rules = tmp_path / "rules.yaml"
    thesis = (REPO_ROOT / "src/hdsim/structural/rule_tables/thesis.yaml").read_text()
    rules.write_text(thesis)
    config = tmp_path / "c.yaml"
    config.write_text(f"fuzzy: {{rules: {rules}}}\n")
    edited = thesis.replace("Medium: {Negative: Positive, Zero: Positive, Positive: Zero}",
                            "Medium: {Negative: Zero, Zero: Zero, Positive: Zero}")
    assert edited != thesis
    first, second = _compare_twice(capsys, tmp_path / "o", config, lambda: rules.write_text(edited))
    assert "0 of 1 runs already done" in first and "0 of 1 runs already done" in second


def test_editing_a_path_csv_between_two_compares_recomputes(tmp_path, capsys):
    import csv

    points = tmp_path / "path.csv"
    points.write_text("x_mm,y_mm\n5,0\n5,5\n0,5\n")
    config = tmp_path / "c.yaml"
    config.write_text(f"reference:\n  kind: tip-path\n  path: {{shape: csv, csv: {points}}}\n")
    out = tmp_path / "o"
    first, second = _compare_twice(capsys, out, config,
                                   lambda: points.write_text("x_mm,y_mm\n10,0\n10,10\n0,10\n"),
                                   methods="pi")
    assert "0 of 1 runs already done" in second
    row = next(csv.DictReader((out / "compare.csv").open()))
    config.write_text(f"reference:\n  kind: tip-path\n  path: {{shape: csv, csv: {points}}}\n")
    _, third = _compare_twice(capsys, out, config, lambda: None, methods="pi")
    assert "1 of 1 runs already done" in third                    # unchanged: from the cache
    assert next(csv.DictReader((out / "compare.csv").open())) == row


def test_a_path_csv_that_is_not_a_regular_file_is_refused(tmp_path):
    import os

    fifo = tmp_path / "path.csv"
    os.mkfifo(fifo)
    config = tmp_path / "c.yaml"
    config.write_text(f"reference:\n  kind: tip-path\n  path: {{shape: csv, csv: {fifo}}}\n")
    proc = _py("-m", "experiments.compare", "--config", str(config), "--duration", "0.1",
               "--methods", "pi", "--rerun", "off", "--out", str(tmp_path / "o"))
    _one_line_exit_2(proc.returncode, proc.stderr, "reference.path.csv", "not a regular file")


CONTROLLER = """
import numpy as np
import gains
from hdsim.controllers.python_api import PythonController

class P(PythonController):
    def step(self, t, x, v, reference):
        return -gains.K * (x / self.config.plant.counts_per_rad - reference.x_m)
"""


def test_editing_a_module_a_python_controller_imports_from_beside_it_recomputes(tmp_path):
    """ctrl.py imports gains.py beside it, which imports lib/k.py: an edit of either runs the
    controller again (each compare a new process, as a user's)."""
    import subprocess
    import sys

    from hdsim import REPO_ROOT

    (tmp_path / "ctrl.py").write_text(CONTROLLER)
    (tmp_path / "gains.py").write_text("from lib.k import K\n")
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "__init__.py").write_text("")
    (tmp_path / "lib" / "k.py").write_text("K = 20.0\n")

    def compare():
        proc = subprocess.run([sys.executable, "-m", "experiments.compare", "--duration", "0.3",
                               "--methods", "ctrl.py:P", "--rerun", "off", "--workers", "1",
                               "--out", "o"], capture_output=True, text=True, cwd=tmp_path,
                              timeout=300, env={**__import__("os").environ,
                                                "PYTHONPATH": f"{REPO_ROOT / 'src'}:{REPO_ROOT}:{tmp_path}"})
        assert proc.returncode == 0, proc.stderr
        line = next(ln for ln in proc.stdout.splitlines() if ln.startswith("| ctrl.py:P"))
        return proc.stderr, line

    _, first = compare()
    err, same = compare()
    assert "1 of 1 runs already done" in err and same == first
    (tmp_path / "lib" / "k.py").write_text("K = 2.0\n")
    err, weaker = compare()
    assert "0 of 1 runs already done" in err and weaker != first
    (tmp_path / "gains.py").write_text("K = 20.0\n")
    err, back = compare()
    assert "0 of 1 runs already done" in err and back == first


# -- a failed run scores as failed ------------------------------------------------------------

FAILING = """
import numpy as np
from hdsim.controllers.python_api import PythonController

class Crash(PythonController):       # raises at t = 0.1 s on every seed
    def step(self, t, x, v, reference):
        if t >= 0.1:
            raise RuntimeError("boom")
        return np.zeros(2)

class Flaky(Crash):                   # only on seed 1
    def step(self, t, x, v, reference):
        return super().step(t if self.config.sim.seed == 1 else 0.0, x, v, reference)
"""


def test_a_crashed_controller_ranks_last_out_of_the_means_and_tests(tmp_path, capsys):
    import csv

    path = tmp_path / "failing.py"
    path.write_text(FAILING)
    crash, flaky = f"{path}:Crash", f"{path}:Flaky"
    out = tmp_path / "o"
    code, printed, err = _main(capsys, "experiments.compare", "--duration", "0.5", "--seeds", "2",
                               "--methods", f"{crash},pi,{flaky}", "--rerun", "off",
                               "--workers", "1", "--out", str(out))
    assert code == 0, err
    md = (out / "compare.md").read_text()
    assert md[md.index("| method |"):] in printed                  # the table as printed
    rank = {line.split(" | ")[1]: line.split(" | ")[0].strip("| ") for line in md.splitlines()
            if line.startswith("| ") and line.split(" | ")[0].strip("| ").isdigit()}
    assert rank == {"pi": "1", flaky: "2", crash: "3"}
    row = {}                                  # the summary table's rows (the time course follows)
    for line in md.splitlines():
        row.setdefault(line.split(" | ")[0].strip("| "), line)
    assert "| — / — |" in row[crash] and "| 2 of 2 (seeds 0, 1) |" in row[crash]
    assert "| 1 of 2 (seed 1) |" in row[flaky] and "| no |" in row["pi"]
    failed = [ln for ln in md.splitlines() if ln.startswith("- ")]
    assert len(failed) == 3 and all("raised RuntimeError: boom" in ln for ln in failed)
    assert f"- {flaky} seed 1: t = 0.100 s" in md and f"- {crash} seed 0: t = 0.100 s" in md
    tests = [ln for ln in md.splitlines() if " < " in ln and ln.startswith("| ") and "pair" not in ln]
    assert tests == [f"| pi < {flaky} | — (failed runs: not tested) | — |",
                     f"| {flaky} < {crash} | — (failed runs: not tested) | — |"]
    rows = list(csv.DictReader((out / "compare.csv").open()))
    by = {(r["method"], r["seed"], r["motor"]): r for r in rows}
    for key, r in by.items():
        failed_run = key[0] == crash or key[:2] == (flaky, "1")
        assert bool(r["failure"]) == failed_run and r["diverged"] == str(failed_run), key
        assert (r["pi_index"] == "") == failed_run, key
    flaky_mean = sum(float(by[(flaky, "0", m)]["pi_index"]) for m in "12") / 2
    assert f"| 2 | {flaky} | {flaky_mean:.2f} | — | 1 | 1 |" in md   # seed 0 alone


# -- the output folder: only hdsim's own files are replaced or removed -----------------------

RUN = ["hdsim", "run", "--controller", "pi", "--duration", "0.1", "--rerun", "off"]
COMPARE = ["experiments.compare", "--duration", "0.1", "--methods", "pi", "--rerun", "off",
           "--workers", "1"]


@pytest.mark.parametrize("command", [RUN, COMPARE], ids=["run", "compare"])
def test_a_users_tmp_file_in_out_is_kept_and_only_hdsims_temporaries_go(tmp_path, capsys,
                                                                       command):
    out = tmp_path / "o"
    out.mkdir()
    mine = [out / ".something.tmp", out / ".notes.txt.tmp"]
    for p in mine:
        p.write_text("the user's")
    killed = out / ".summary.json.k1ll3d00.hdsim-tmp"           # what a killed write leaves
    killed.write_text("{")
    code, _, err = _main(capsys, *command, "--out", str(out))
    assert code == 0, err
    assert all(p.read_text() == "the user's" for p in mine) and not killed.exists()


@pytest.mark.parametrize("command", [RUN, COMPARE], ids=["run", "compare"])
def test_the_config_file_in_out_is_not_replaced(tmp_path, capsys, command):
    out = tmp_path / "o"
    out.mkdir()
    config = out / "config.yaml"
    text = "# my plant, commented\nsim:\n  seed: 3\n"
    config.write_text(text)
    code, _, err = _main(capsys, *command, "--config", str(config), "--out", str(out))
    _one_line_exit_2(code, err, "--out", "config.yaml is the --config file")
    assert config.read_text() == text and sorted(p.name for p in out.iterdir()) == ["config.yaml"]
    # the config.yaml a run wrote, given back as it is, runs again (its text is rewritten as is)
    other = tmp_path / "p"
    code, _, err = _main(capsys, *command, "--config", str(config), "--out", str(other))
    assert code == 0, err
    written = (other / "config.yaml").read_text()
    code, _, err = _main(capsys, *command, "--config", str(other / "config.yaml"),
                         "--out", str(other))
    assert code == 0, err
    assert (other / "config.yaml").read_text() == written


@pytest.mark.parametrize("command", [RUN, COMPARE, "sweep"])
@pytest.mark.parametrize("problem", ["missing csv", "out of the workspace"])
def test_an_error_building_the_run_leaves_nothing_behind(tmp_path, capsys, command, problem):
    path = ({"shape": "csv", "csv": str(tmp_path / "none.csv")} if problem == "missing csv"
            else {"shape": "circle", "radius_mm": 400.0})
    import yaml

    config = tmp_path / "c.yaml"
    config.write_text(yaml.safe_dump({"reference": {"kind": "tip-path", "path": path}}))
    if command == "sweep":       # the second grid point's path only
        config.write_text(yaml.safe_dump({"sweep": {"methods": ["pi"], "grid": {
            "reference.path": [{"shape": "circle"}, path]}}, "reference": {"kind": "tip-path"},
            "sim": {"duration": 0.1}}))
        command = ["experiments.sweep", "--workers", "1", "--grid"]
    else:
        command = [*command, "--config"]
    out = tmp_path / "new" / "o"
    code, _, err = _main(capsys, *command, str(config), "--out", str(out))
    _one_line_exit_2(code, err, "reference.path")
    assert not (tmp_path / "new").exists()


def test_an_error_inside_the_lock_removes_the_folders_it_made_and_nothing_else(tmp_path):
    from hdsim.cli import out_lock

    with pytest.raises(ConfigError), out_lock(tmp_path / "a" / "b", "a test", ()):
        raise ConfigError("found late")
    assert not (tmp_path / "a").exists()
    kept = tmp_path / "kept"
    kept.mkdir()
    with pytest.raises(ConfigError), out_lock(kept, "a test", ()):
        raise ConfigError("found late")
    assert kept.is_dir()                                 # not made by it: stays
    with pytest.raises(ConfigError), out_lock(tmp_path / "c", "a test", ()):
        (tmp_path / "c" / "result.csv").write_text("done before the error")
        raise ConfigError("found late")
    assert (tmp_path / "c" / "result.csv").exists()      # what was finished stays


def _files(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*")
                  if p.is_file() and "cache" not in p.parts)


def test_results_an_older_compare_left_are_removed_and_nothing_else(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (out / "figures").mkdir()
    mine = [out / "notes.md", out / "figures" / "my_own.png", out / ".keep"]
    for p in mine:
        p.write_text("the user's")
    outside = tmp_path / "outside.txt"
    outside.write_text("not in --out")
    base = ["experiments.compare", "--duration", "0.1", "--workers", "1", "--out", str(out)]
    code, _, err = _main(capsys, *base, "--methods", "pi,fuzzy-wavelet", "--seeds", "2",
                         "--rerun", "save")
    assert code == 0, err
    before = _files(out)
    assert "runs/fuzzy-wavelet/seed1/summary.json" in before and "compare.rrd" in before
    assert any("fuzzy-wavelet" in f and f.startswith("figures/") for f in before)
    code, _, err = _main(capsys, *base, "--methods", "pi", "--rerun", "off")
    assert code == 0, err
    after = _files(out)
    assert not any("fuzzy-wavelet" in f for f in after)            # runs and figures
    assert "compare.rrd" not in after and "runs/pi/seed1/summary.json" not in after
    assert "runs/pi/seed0/summary.json" in after and not (out / "runs" / "fuzzy-wavelet").exists()
    assert all(p.read_text() == "the user's" for p in mine) and outside.exists()
    assert sum("removed" in ln and "earlier run" in ln for ln in err.splitlines()) == 1
    # a crafted record naming files outside --out removes none of them
    import json

    record = json.loads((out / ".hdsim-results.json").read_text())
    (out / ".hdsim-results.json").write_text(json.dumps(
        [*record, "../outside.txt", str(outside), "notes.md/../../outside.txt"]))
    # (and lists none of the run files there: a compare would replace them, so it is refused)
    before = _files(out)
    code, _, err = _main(capsys, *base, "--methods", "pi,fuzzy-wavelet", "--rerun", "off")
    assert code == 2 and "that hdsim did not write there" in err, err
    assert outside.exists() and all(p.exists() for p in mine) and _files(out) == before
    assert isinstance(json.loads((out / ".hdsim-results.json").read_text()), list)  # as it was


def test_results_an_older_sweep_or_run_left_are_removed(tmp_path, capsys):
    grid = tmp_path / "g.yaml"
    out = tmp_path / "s"
    for key, value in (("pi_loopshaped.phase_margin_deg", 45.0), ("adaptive.k", 0.05)):
        grid.write_text(f"sweep:\n  methods: [pi]\n  grid:\n    {key}: [{value}]\n"
                        "sim:\n  duration: 0.1\n")
        code, _, err = _main(capsys, "experiments.sweep", "--grid", str(grid), "--workers", "1",
                             "--out", str(out))
        assert code == 0, err
    assert not any("phase_margin_deg" in f for f in _files(out)), _files(out)
    assert any("adaptive.k" in f for f in _files(out))
    run = tmp_path / "r"
    for rerun in ("save", "off"):
        code, _, err = _main(capsys, *RUN[:-1], rerun, "--out", str(run))
        assert code == 0, err
    assert not (run / "run.rrd").exists() and (run / "summary.json").exists()
