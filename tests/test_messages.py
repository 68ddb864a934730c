"""An error names what the user typed, the way they typed it, and says what is wrong with it
(issue 33): a relative path as given (not resolved, not normalised: ``./x.yaml``), a number
as written (``1e9``, not ``1000000000.0``), a YAML value as written, the option a bad name
came in. One row per error path of the commands; each in this process, from a folder of
its own, so that relative paths mean something."""

import pytest
from reliability_helpers import _main, _one_line_exit_2

BAD_CONFIG = "plant:\n  kinematic_error_wave: 5\n"       # the field's range is [0, 0.01]
CLASSLESS = "class C:\n    pass\n"
TYPO = "sim:\n  durtion: 1\n"                           # an unknown key, in a file of each kind
TYPO_GRID = "sweep:\n  grid: {sim.seed: [0]}\n" + TYPO
TWICE = "compare:\n  members: [0, 0]\n"
UNKNOWN = "config key 'sim.durtion': unknown"

# (command line, what the one line must end with or hold)
CASES = [
    (["hdsim", "run", "--controller", "pi", "--config", "./missing.yaml"],
     "config file './missing.yaml': cannot be read (No such file or directory)"),
    (["hdsim", "compare", "--config", "./folder/"],
     "config file './folder/': is a folder, not a regular file"),
    (["hdsim", "sweep", "--grid", "./folder/"],
     "config file './folder/': is a folder, not a regular file"),
    (["hdsim", "run", "--controller", "pi", "--config", "./bad.yaml"],
     "config file './bad.yaml': config key 'plant.kinematic_error_wave': expected a value >= 0.0 "
     "and <= 0.01, got 5"),
    # a key the file holds: the file named as typed, then the key's path (was the key alone)
    (["hdsim", "compare", "--config", "./typo.yaml"], f"config file './typo.yaml': {UNKNOWN}"),
    (["hdsim", "faults", "--config", "./typo.yaml"], f"config file './typo.yaml': {UNKNOWN}"),
    (["hdsim", "beyond", "--config", "./typo.yaml"], f"config file './typo.yaml': {UNKNOWN}"),
    (["hdsim", "sweep", "--grid", "./typo_grid.yaml"], f"config file './typo_grid.yaml': {UNKNOWN}"),
    (["hdsim", "sensitivity", "--space", "./typo.yaml"],
     "config file './typo.yaml': config key 'space': expected a mapping of dotted keys to ranges"),
    (["hdsim", "calibrate", "--space", "./typo.yaml"],
     "config file './typo.yaml': config key 'space': expected a mapping of dotted keys to ranges"),
    (["hdsim", "compare", "--config", "./twice.yaml"],
     "config file './twice.yaml': config key 'compare.members': member 0 given more than once"),
    (["hdsim", "run", "--controller", "pi", "--out", "./file.txt"],
     "--out: ./file.txt cannot be a folder"),
    (["hdsim", "compare", "--out", "./file.txt/sub/"], "--out: ./file.txt/sub/ cannot be a folder"),
    (["hdsim", "run", "--controller", "pi", "--duration", "1e9"],
     "--duration: expected seconds in (0, 3600], got 1e9"),
    (["hdsim", "faults", "--duration", "-1"], "--duration: expected seconds in (0, 3600], got -1"),
    (["hdsim", "compare", "--seeds", "1_000_000"],
     "--seeds: expected a whole number in [1, 1000], got 1_000_000"),
    (["hdsim", "compare", "--workers", "0_0"],
     "--workers: expected a whole number in [1, 512], got 0_0"),
    (["hdsim", "run", "--controller", "pi", "--seed", "-01"],
     "--seed: expected a whole number >= 0, got -01"),
    (["hdsim", "trace-structure", "--method", "pi", "--motor", "03"],
     "--motor: expected 1 or 2, got 03"),
    (["hdsim", "run", "--controller", "./nofile.py:C"],
     "controller './nofile.py:C': no file ./nofile.py"),
    (["hdsim", "run", "--controller", "./classless.py"],
     "controller './classless.py': name the class in it to run, as ./classless.py:ClassName"),
    (["hdsim", "compare", "--methods", "pi,,fuzzy-rbf"],
     "--methods pi,,fuzzy-rbf: an empty name between commas"),
    (["hdsim", "compare", "--methods", "pi,nope"], "--methods: unknown controller 'nope'"),
    (["hdsim", "compare", "--members", "0,²"],                  # was a traceback: int("²")
     "--members: expected members like 0-7 or 0,3,5, got '0,²'"),
    (["hdsim", "compare", "--members", "٣"],                    # ran member 3
     "--members: expected members like 0-7 or 0,3,5, got '٣'"),
    (["hdsim", "faults", "--methods", "./nofile.py:C"],
     "--methods: controller './nofile.py:C': no file ./nofile.py"),
]


@pytest.mark.parametrize("argv, said", CASES, ids=[" ".join(a[1:]) for a, _ in CASES])
def test_an_error_names_what_was_typed_as_it_was_typed(tmp_path, capsys, monkeypatch, argv, said):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "folder").mkdir()
    (tmp_path / "file.txt").write_text("")
    (tmp_path / "bad.yaml").write_text(BAD_CONFIG)
    (tmp_path / "classless.py").write_text(CLASSLESS)
    for name, text in (("typo", TYPO), ("typo_grid", TYPO_GRID), ("twice", TWICE)):
        (tmp_path / f"{name}.yaml").write_text(text)
    recording = ["--rerun", "off"] if argv[1] in ("run", "compare") else []
    proc = _main(capsys, *argv, *recording, *([] if "--out" in argv else ["--out", "out"]))
    _one_line_exit_2(proc, said)
    after = proc.stderr.split(said, 1)[1].strip()
    assert not after or after[0] in ";(", proc.stderr        # "got 5", not "got 5.0"
