"""hdsim's public API and command: the names ``import hdsim`` offers (imported on first use)
with reference docstrings, the controller registry full wherever it is imported from, the
catalog's variants from one table, each basis saying whether its nodes have positions, the
``hdsim`` command with one subcommand per module of hdsim.commands."""

import inspect
import pkgutil
import subprocess
import sys

import numpy as np
import pytest

import hdsim
import hdsim.commands
from hdsim import REPO_ROOT
from hdsim.catalog import CONTROLLERS, THESIS_BASES, describe, network_nodes
from hdsim.config import load_config
from hdsim.console import COMMANDS
from hdsim.console import main as hdsim_main
from hdsim.sim.io import read_run_data, write_run_data
from hdsim.sim.loop import Status
from hdsim.viz import recording


@pytest.mark.parametrize("name", hdsim.__all__)
def test_every_public_name_resolves_and_is_documented(name):
    value = getattr(hdsim, name)
    assert value is getattr(hdsim, name) and inspect.getdoc(value), name


@pytest.mark.parametrize("name", ["load_config", "simulate", "build", "make_controller", "run_jobs"])
def test_the_entry_points_have_args_returns_raises(name):
    doc = inspect.getdoc(getattr(hdsim, name))
    sections = [line.strip() for line in doc.splitlines() if line.strip().endswith(":")]
    assert {"Args:", "Returns:", "Raises:"} <= set(sections), name
    documented = {line.split(":")[0].strip().lstrip("*") for line in doc.split("Args:")[1]
                  .split("Returns:")[0].splitlines() if ":" in line and line.startswith("    ")
                  and not line.startswith("     ")}
    params = set(inspect.signature(getattr(hdsim, name)).parameters)
    assert documented == params, (name, documented ^ params)


def test_the_registry_is_full_wherever_it_is_imported_from():
    code = ("import sys; from hdsim.catalog import CONTROLLERS; print(len(CONTROLLERS.names()), "
            "'hdsim.study' in sys.modules)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == [str(len(CONTROLLERS.names())), "False"]
    assert hdsim.CONTROLLERS is CONTROLLERS and "pi" in CONTROLLERS
    noqa = [p for p in (REPO_ROOT / "src").rglob("*.py")
            if "import hdsim.catalog  # noqa" in p.read_text(encoding="utf-8")]
    assert noqa == []


def test_a_compare_without_a_recording_nor_seeds_imports_neither_rerun_nor_scipy_stats(tmp_path):
    """Nothing imported that the command does not use: the figures' colours sit apart from
    the recording (rerun), and one seed has no interval nor paired test (scipy.stats)."""
    code = ("import sys; from experiments.compare import main; "
            f"code = main(['--methods', 'pi', '--duration', '0.01', '--workers', '1', "
            f"'--rerun', 'off', '--out', {str(tmp_path / 'o')!r}]); "
            "print(code, 'rerun' in sys.modules, 'scipy.stats' in sys.modules)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=REPO_ROOT, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split()[-3:] == ["0", "False", "False"]


@pytest.mark.parametrize("basis", THESIS_BASES)
def test_each_thesis_network_has_its_static_fuzzy_and_soft_variants(basis):
    for prefix, rule in (("static", "static"), ("fuzzy", "fuzzy"), ("soft-fuzzy", "fuzzy")):
        info = describe(f"{prefix}-{basis}")
        assert (info.basis, info.rule) == (basis, rule)
    assert describe(f"fuzzy-{basis}").about == THESIS_BASES[basis]


@pytest.mark.parametrize("name", [n for n in CONTROLLERS.names() if describe(n).basis])
def test_a_basis_says_whether_its_nodes_have_positions_and_the_views_read_it(name):
    config = load_config()
    nodes = network_nodes(name, config)
    assert nodes.positioned == bool(np.isfinite(nodes.position_deg).any())   # stacked: its angle nodes
    assert recording.layout(config, name).network == ("positions" if nodes.positioned else "harmonics")


def test_the_fourier_network_has_harmonics_not_positions():
    assert not network_nodes("fuzzy-fourier", load_config()).positioned
    assert network_nodes("fuzzy-rbf", load_config()).positioned


def test_every_module_of_hdsim_commands_is_a_subcommand():
    modules = {m.name for m in pkgutil.iter_modules(hdsim.commands.__path__)}
    assert {module for module, _ in COMMANDS.values()} == modules
    shims = {p.stem for p in (REPO_ROOT / "experiments").glob("*.py")} - {"__init__"}
    assert shims == modules - {"run", "view"}           # python -m hdsim run | view


@pytest.mark.parametrize("name", list(COMMANDS))
def test_each_subcommand_has_its_help(name, capsys):
    with pytest.raises(SystemExit) as done:
        hdsim_main([name, "--help"])
    assert done.value.code == 0
    assert capsys.readouterr().out.startswith(f"usage: hdsim {name} ")


def test_an_unknown_or_missing_subcommand_is_one_line_and_exit_2(capsys):
    assert hdsim_main(["compair"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "unknown command 'compair'" in err and "compare" in err
    assert hdsim_main([]) == 2 and "usage: hdsim <command>" in capsys.readouterr().err
    assert hdsim_main(["--help"]) == 0
    listed = capsys.readouterr().out
    assert all(f"  {name} " in listed for name in COMMANDS)


def test_the_checkouts_experiments_run_the_same_command():
    proc = subprocess.run([sys.executable, "-m", "experiments.compare", "--help"], cwd=REPO_ROOT,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout.startswith("usage: hdsim compare "), proc.stderr


FAILING = """
from hdsim.controllers.python_api import PythonController


class Fails(PythonController):
    def step(self, t, x_counts, v, reference):
        if t > 0.02:
            raise RuntimeError("on purpose")
        return [0.0, 0.0]
"""


def test_a_run_keeps_how_it_ended_as_a_status_through_the_cache(tmp_path):
    (tmp_path / "fails.py").write_text(FAILING)
    config = load_config(sim={"duration": 0.05})
    run = hdsim.simulate(config, f"{tmp_path / 'fails.py'}:Fails")
    assert run.status is Status.CONTROLLER_ERROR and "on purpose" in run.diverged
    assert hdsim.simulate(config, "pi").status is Status.ENDED
    write_run_data(run, tmp_path / "run.npz")
    again = read_run_data(tmp_path / "run.npz", config, run.controller)
    assert again.status is Status.CONTROLLER_ERROR and again.diverged == run.diverged
