"""The calibration (hdsim.study; python -m experiments.calibrate), its sensitivity helpers
and the random friction family (the metrics' tests: tests/test_metrics.py)."""

import csv
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

import hdsim.sim.batch as batch
from experiments.calibrate import main as calibrate_main
from hdsim.commands.calibrate import DEFAULT_SPACE
from hdsim.config import load_config
from hdsim.friction.profiles import RANDOM_RIPPLE, ProfileParams, make_profile
from hdsim.params import ConfigError
from hdsim.study import calibrate, sensitivity
from hdsim.study.compare import read_compare_config
from hdsim.study.objective import METHODS, UNUSED_SECTIONS, ObjectiveWeights, canonical, objective_terms
from hdsim.study.space import read_space

SPACE = {
    "space": {"fuzzy.weight_filter_tau": {"low": 0.05, "high": 2.0, "log": True},
              "adaptive.k_sl": {"low": 1.0, "high": 10.0}},
    "study": {"seeds": 1, "duration": 1.0, "low_fidelity": [[0.5, 1]], "startup_trials": 2},
    "validation": {"seeds": [], "profiles": []},
}


@pytest.fixture
def study_extra():
    """A test that runs the calibration needs its extra (optuna): skipped without it."""
    pytest.importorskip("optuna")


def _space_file(tmp_path: Path, data: dict) -> Path:
    path = tmp_path / "space.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _rows(path: Path) -> list[dict]:
    with open(path) as fh:
        return list(csv.DictReader(fh))


@pytest.mark.usefixtures("study_extra")
def test_tiny_study_writes_its_files_and_a_second_call_runs_only_the_new_trials(tmp_path, monkeypatch):
    space = _space_file(tmp_path, SPACE)
    out = tmp_path / "cal"
    ran: list[dict] = []
    real = batch._run_job

    def counting(job, entry):
        ran.append((job.controller, job.config))
        return real(job, entry)

    monkeypatch.setattr(batch, "_run_job", counting)
    argv = ["--space", str(space), "--workers", "1", "--out", str(out)]
    assert calibrate_main([*argv, "--trials", "2"]) == 0
    assert (out / "study.log").stat().st_size > 0
    first = _rows(out / "trials.csv")
    assert [r["trial"] for r in first] == ["0", "1"]
    assert {r["state"] for r in first} <= {"COMPLETE", "PRUNED"}
    # trial 0 is the a-priori set and, first of its rung, runs at full fidelity
    assert first[0]["state"] == "COMPLETE" and float(first[0]["fuzzy.weight_filter_tau"]) == 0.5
    for column in ("objective", "pi_term", "node_term", "inversions", "ranking",
                   "pi_err_fuzzy-wavelet", "nodes_err_fuzzy-rbf"):
        assert first[0][column] != ""
    best = yaml.safe_load((out / "best.yaml").read_text())
    complete = [r for r in first if r["state"] == "COMPLETE"]
    top = min(complete, key=lambda r: float(r["objective"]))
    assert best["fuzzy"]["weight_filter_tau"] == pytest.approx(float(top["fuzzy.weight_filter_tau"]))
    assert best["adaptive"]["k_sl"] == pytest.approx(float(top["adaptive.k_sl"]))
    config, methods, _, _ = read_compare_config(out / "best.yaml")   # the compare takes it as it is
    assert methods == list(METHODS) and config.adaptive.k_sl == best["adaptive"]["k_sl"]
    assert (out / "validation.md").exists() and (out / "validation.csv").exists()
    assert not list(out.rglob("*.parquet")) and not list(out.rglob("*.hdsim-tmp"))   # metrics only, whole

    ran.clear()
    assert calibrate_main([*argv, "--trials", "3"]) == 0
    second = _rows(out / "trials.csv")
    assert [r["trial"] for r in second] == ["0", "1", "2"]
    assert second[:2] == first                           # the old trials untouched
    new = read_space(space).config({k: float(second[2][k]) for k in SPACE["space"]})
    assert ran                                           # only the new trial's runs
    for method, config in ran:
        want = canonical(new, method)
        assert (config.fuzzy, config.adaptive) == (want.fuzzy, want.adaptive)


def test_objective_of_a_hand_made_table():
    e = math.e
    table = {   # method: (PI index, nodes); each PI's |ln(sim/thesis)| and node term beside it
        "fuzzy-wavelet": (25.82 * e, 28.0),             # |ln| 1, nodes 0
        "fuzzy-fourier": (90.43, 0.0),                  # 0, ln(9/1)
        "pi": (20.0, float("nan")),                     # ln(208.79/20)
        "fuzzy-rbf": (683.6 / e, 44.0),                 # 1, ln(46/45)
        "sanner-wavelet": (6993.4 * e**2, 300.0),       # 2, not fitted
    }
    rows = [{"method": m, "member": 0, "seed": 0, "motor": 1, "failure": "", "pi_index": pi,
             "avg_nodes_last20s": n, "nodes_at_45s": 30.0 if m == "fuzzy-wavelet" else n,
             "f_hat_rel_rms": 0.5, "diverged": m == "sanner-wavelet",
             "sliding_fraction": 0.1 if m == "fuzzy-wavelet" else 0.0}   # the wavelet left A_d
            for m, (pi, n) in table.items()]
    weights = ObjectiveWeights(node_weight=2.0, inversion_penalty=0.25, diverged_penalty=3.0,
                               target_penalty=0.5)
    terms = objective_terms(rows, weights)
    pi_term = (1 + 0 + math.log(208.79 / 20.0) + 1 + 2) / 5
    node_term = (0 + math.log(9.0) + math.log(46.0 / 45.0)) / 3        # the three fuzzy networks
    # sim ranking pi (20) < wavelet (70.2) < fourier (90.4) < rbf (251) < sanner: pi is ahead
    # of wavelet and of Fourier, two inversions
    assert terms["ranking"] == "pi < fuzzy-wavelet < fuzzy-fourier < fuzzy-rbf < sanner-wavelet"
    assert terms["inversions"] == 2 and terms["diverged"] == 1
    assert terms["pi_term"] == pytest.approx(pi_term, rel=1e-12)
    assert terms["node_term"] == pytest.approx(node_term, rel=1e-12)
    assert terms["nodes_err_sanner-wavelet"] == pytest.approx(math.log(301.0 / 221.0), rel=1e-12)
    # the verdict's 13 targets: missed are the ranking, PI's factor (0.096) and Sanner's (7.4),
    # Fourier's count (0 of 4–16) and Sanner's (300 of 180–260), and the wavelet's A_d; met are
    # the other three factors, the wavelet's and RBF's counts, the wavelet's 30 nodes at 45 s
    # and RBF behind PI (251 against 20) inside A_d
    assert (terms["targets_missed"], terms["targets_judged"]) == (6, 13)
    assert terms["objective"] == pytest.approx(
        pi_term + 2.0 * node_term + 0.25 * 2 + 3.0 * 1 + 0.5 * 6, rel=1e-12)
    rows[0]["sliding_fraction"] = 0.0                   # the A_d target alone moves by a step
    assert objective_terms(rows, weights)["objective"] == pytest.approx(terms["objective"] - 0.5)


@pytest.mark.parametrize("change, words", [
    ({"fuzzy.weight_filter_tau": {"low": -1.0, "high": 2.0}}, "fuzzy.weight_filter_tau"),
    ({"fuzzy.weight_filter_tau": {"low": 1.0, "high": 2.0}}, "a-priori value 0.5 is outside"),
    ({"fuzzy.weight_filter_tau": {"low": 2.0, "high": 1.0}}, "low < high"),
    ({"fuzzy.tau": {"low": 0.1, "high": 1.0}}, "'fuzzy.tau': unknown"),
    ({"adaptive.k_sl": {"lo": 1.0, "high": 10.0}}, "'space.adaptive.k_sl.lo': unknown"),
    ({"fuzzy": {"low": 0.1, "high": 1.0}}, "fuzzy"),
    ({"sim.compute_delay": {"low": 0.0, "high": 1e-3, "step": 3e-4}}, "whole intervals"),
    ({"sim.compute_delay": {"low": 0.0, "high": 1e-3, "step": 1e-9}}, "whole intervals"),
    ({"sim.compute_delay": {"low": 0.0, "high": 2e-3, "step": 5e-4}}, "sim.compute_delay"),
    ({"sim.compute_delay": {"low": 0.0, "high": 1e-4, "step": 5e-5}}, "not on the grid"),
    ({"fuzzy.weight_filter_tau": {"low": 0.1, "high": 1.1, "log": True, "step": 0.5}},
     "linear range"),
])
@pytest.mark.usefixtures("study_extra")
def test_bad_space_is_one_line_and_exit_2(tmp_path, capsys, change, words):
    data = {**SPACE, "space": {**SPACE["space"], **change}}
    out = tmp_path / "cal"
    code = calibrate_main(["--space", str(_space_file(tmp_path, data)), "--trials", "2",
                           "--workers", "1", "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and err.startswith("error:") and words in err
    assert not out.exists()                               # nothing simulated or written


def test_a_range_with_a_step_is_sampled_on_its_grid(tmp_path):
    """The study's distribution and the sensitivity's samples keep a range with a step on its
    grid (here sim.compute_delay's base in steps of 20 µs)."""
    data = {**SPACE, "space": {"sim.compute_delay": {"low": 0.0, "high": 8e-5, "step": 2e-5}}}
    space = read_space(_space_file(tmp_path, data))
    (delay,) = space.constants
    assert delay.step == 2e-5
    assert calibrate._distributions(space)["sim.compute_delay"].step == 2e-5
    for u, want in ((0.0, 0.0), (2.9e-5, 2e-5), (3.1e-5, 4e-5), (7.9e-5, 8e-5)):
        assert sensitivity.to_params(space, ["sim.compute_delay"], np.array([u]))["sim.compute_delay"] == \
            pytest.approx(want, abs=1e-15)


def test_validation_seeds_must_be_held_out(tmp_path):
    data = {**SPACE, "validation": {"seeds": [0, 5], "profiles": []}}
    with pytest.raises(ConfigError, match="held-out"):
        read_space(_space_file(tmp_path, data))


def test_rungs_are_cut_to_the_full_length_and_end_at_full_fidelity(tmp_path):
    space = read_space(_space_file(tmp_path, {**SPACE, "study": {"low_fidelity": [[20, 1], [120, 1]]}}),
                       seeds=3, duration=60.0)
    assert space.rungs == [(20.0, 1), (60.0, 1), (60.0, 3)]


def test_default_space_file_reads():
    """Issue 30, item 8: at most 8 shared constants, fitted on 4 family members × 2 seeds and
    validated on 4 others."""
    space = read_space(DEFAULT_SPACE)
    assert 2 <= len(space.constants) <= 8
    for c in space.constants:
        assert c.low <= c.prior <= c.high
    assert len(space.study.members) == 4 and space.study.seeds == 2
    assert len(space.fit_runs(space.study.seeds)) == 8
    held_out = [runs for case, _, runs in calibrate.validation_cases(space)
                if case.startswith("held-out members")]
    assert len(held_out) == 1 and {m for m, _ in held_out[0]}.isdisjoint(space.study.members)
    assert len({m for m, _ in held_out[0]}) == 4


@pytest.mark.parametrize("change, words", [
    ({"study": {**SPACE["study"], "members": [0, 0]}}, "'study.members': a member given more than once"),
    ({"validation": {"seeds": [], "profiles": [], "members": [1, 1]}}, "'validation.members': a member"),
    ({"study": {**SPACE["study"], "members": [0, 1]},
      "validation": {"seeds": [], "profiles": [], "members": [1, 2]}}, "must not be fit members"),
    ({"validation": {"seeds": [], "profiles": [], "members": [0, 3]}}, "the fit's own profile (member 0)"),
    ({"friction": {"profile": {"name": "two-lobe"}}, "study": {**SPACE["study"], "members": [0, 1]}},
     "profile 'two-lobe' has no family members"),
])
def test_members_of_the_fit_and_the_validation_are_checked(tmp_path, change, words):
    with pytest.raises(ConfigError) as info:
        read_space(_space_file(tmp_path, {**SPACE, **change}))
    assert words in str(info.value)


@pytest.mark.usefixtures("study_extra")
def test_a_study_on_family_members_fits_on_its_members_and_validates_on_the_others(tmp_path, monkeypatch):
    """Every rung runs each fit member on its seeds; the validation runs the held-out members
    and writes the verdict's targets beside the objective's terms."""
    data = {**SPACE, "study": {**SPACE["study"], "members": [0, 1]},
            "validation": {"seeds": [], "profiles": [], "members": [2], "member_seeds": [3]}}
    out = tmp_path / "cal"
    ran: list[tuple] = []
    real = batch._run_job

    def counting(job, entry):
        ran.append((job.config.sim.duration, job.config.friction.profile.seed, job.config.sim.seed))
        return real(job, entry)

    monkeypatch.setattr(batch, "_run_job", counting)
    assert calibrate_main(["--space", str(_space_file(tmp_path, data)), "--trials", "1",
                           "--workers", "1", "--out", str(out)]) == 0
    runs = {(d, member, seed) for d, member, seed in ran}
    assert {(0.5, 0, 0), (0.5, 1, 0), (1.0, 0, 0), (1.0, 1, 0), (1.0, 2, 3)} == runs
    rows = _rows(out / "validation.csv")
    assert {r["case"] for r in rows} == {"fit (members 0, 1 × seeds 0)", "held-out members 2 × seeds 3"}
    for r in rows:
        assert 0 <= int(r["targets_met"]) <= int(r["targets_judged"]) <= 13
        assert r["verdict"].startswith(f"Verdict ({r['targets_met']} of {r['targets_judged']} targets met")
    assert "issue 30's targets met" in (out / "validation.md").read_text()


def test_sensitivity_maps_log_ranges_and_picks_the_largest():
    space = read_space(DEFAULT_SPACE)
    keys = [c.key for c in space.constants]
    prob = sensitivity.problem(space, keys)
    lows = np.array([b[0] for b in prob["bounds"]])
    highs = np.array([b[1] for b in prob["bounds"]])
    for c, lo, hi in zip(space.constants, sensitivity.to_params(space, keys, lows).values(),
                         sensitivity.to_params(space, keys, highs).values(), strict=True):
        assert lo == pytest.approx(c.low, rel=1e-12) and hi == pytest.approx(c.high, rel=1e-12)
    rows = [{"constant": "a", "output": "x", "mu_star_norm": 0.2},
            {"constant": "b", "output": "x", "mu_star_norm": 1.0},
            {"constant": "a", "output": "y", "mu_star_norm": 0.9},
            {"constant": "c", "output": "y", "mu_star_norm": 0.1}]
    assert sensitivity.important(rows, 2) == ["b", "a"]


def test_random_profile_family_is_seeded_and_within_its_bounds():
    grid = np.linspace(0.0, 2.0 * np.pi, 4096, endpoint=False)
    values = {}
    for seed in range(40):
        f = make_profile(ProfileParams(name="random", mean=0.5, seed=seed))(grid)
        again = make_profile(ProfileParams(name="random", mean=0.5, seed=seed))(grid)
        assert np.array_equal(f, again)                   # same seed, same profile
        assert np.mean(f) == pytest.approx(0.5, abs=1e-12)  # harmonics have zero mean
        ripple = np.max(np.abs(f - 0.5)) / 0.5
        assert RANDOM_RIPPLE[0] - 1e-9 <= ripple <= RANDOM_RIPPLE[1] + 1e-9
        values[seed] = f
    assert not np.array_equal(values[0], values[1])       # another seed, another profile
    spectrum = np.abs(np.fft.rfft(values[0]))[1:8] / len(grid)
    assert np.all(spectrum[:6] > 0) and spectrum[6] < 1e-12   # harmonics 1..6 only


def test_random_profile_from_yaml():
    config = load_config(friction={"profile": {"name": "random", "seed": 7}})
    assert config.friction.profile.seed == 7
    with pytest.raises(ConfigError, match="seed"):
        load_config(friction={"profile": {"name": "random", "seed": -1}})


PERTURBED = {"adaptive": {"k_sl": 6.0, "working_range_counts": 60.0, "k": 0.06},
             "network": {"levels": 3}, "fuzzy": {"weight_filter_tau": 0.05, "weight_threshold": 0.08},
             "sanner": {"threshold": 0.08}, "static": {"nodes": 3},
             "pi_loopshaped": {"phase_margin_deg": 30.0},
             "pid": {"bandwidth": 15.0}, "openloop": {"amplitude": 1.0}}


@pytest.mark.parametrize("method", METHODS)
def test_sections_a_method_never_reads_do_not_change_its_run(method):
    from hdsim.sim.simulator import simulate

    base = load_config(sim={"duration": 1.0})
    changed = load_config(sim={"duration": 1.0},
                          **{s: PERTURBED[s] for s in UNUSED_SECTIONS[method]})
    a, b = simulate(base, method), simulate(changed, method)
    for name in a.series:
        assert np.array_equal(a.series[name], b.series[name]), name
    assert canonical(changed, method) == canonical(base, method)


def test_the_perturbations_matter_where_they_are_read():
    from hdsim.sim.simulator import simulate

    base = load_config(sim={"duration": 1.0})
    for method, section in (("pi", "adaptive"), ("sanner-wavelet", "sanner"), ("fuzzy-wavelet", "adaptive")):
        a = simulate(base, method)
        b = simulate(load_config(sim={"duration": 1.0}, **{section: PERTURBED[section]}), method)
        assert not np.array_equal(a.series["u_V"], b.series["u_V"]), (method, section)


@pytest.mark.usefixtures("study_extra")
def test_each_batch_sends_at_most_one_in_rf_of_its_trials_up_a_rung(tmp_path, monkeypatch):
    """Successive halving within each batch: of n trials at a rung at most ⌊n/rf⌋ (at least
    one) go up, whatever the pruner would keep; trial 0 (the a-priori set) always goes up."""
    space_data = {**SPACE, "study": {**SPACE["study"], "low_fidelity": [[0.25, 1], [0.5, 1]],
                                     "reduction_factor": 3, "startup_trials": 100}}
    space = read_space(_space_file(tmp_path, space_data))
    monkeypatch.setattr(calibrate, "evaluate", lambda configs, *a: [c.adaptive.k_sl for c in configs])
    monkeypatch.setattr(calibrate, "objective_terms", lambda k_sl, w: {
        "objective": k_sl, "pi_term": k_sl, "node_term": 0.0, "inversions": 0, "diverged": 0,
        "targets_missed": 0, "targets_judged": 0, "ranking": "-"})
    monkeypatch.setattr(calibrate, "write_trials", lambda *a: None)
    calibrate.run_study(space, 18, tmp_path / "cal", None, batch=2)       # two batches of 9
    trials = calibrate.finished(calibrate.open_study(space, tmp_path / "cal"))
    assert len(trials) == 18
    rung = {t.number: t.user_attrs["fidelity"][0] for t in trials}
    assert rung[0] == 2 and trials[0].state.name == "COMPLETE"
    for first in (0, 9):
        others = [rung[n] for n in range(first, first + 9) if n != 0]
        assert sum(r >= 1 for r in others) <= len(others) // 3
        assert sum(r >= 2 for r in others) <= 1
    # the pruner's own verdict is kept too: the one promoted is the batch's best
    second = [t for t in trials if t.number >= 9]
    best = min(second, key=lambda t: t.params["adaptive.k_sl"])
    assert rung[best.number] == max(rung[t.number] for t in second)


def test_nearest_ranking_trial_is_the_fewest_inversions_then_the_objective(monkeypatch):
    def trial(number, inversions, objective):
        return SimpleNamespace(number=number, params={"x": number},
                               user_attrs={"terms": {"inversions": inversions, "objective": objective}})

    trials = [trial(0, 3, 8.0), trial(1, 1, 9.0), trial(2, 0, 9.5), trial(3, 0, 9.1), trial(4, 2, 7.0)]
    monkeypatch.setattr(calibrate, "finished", lambda study: trials)
    assert calibrate.nearest_ranking_trial(None).number == 3


@pytest.mark.usefixtures("study_extra")
def test_a_refused_calibrate_leaves_nothing_that_blocks_the_next(tmp_path, capsys, monkeypatch):
    """A fidelity shorter than a control step was refused once study.log held its space,
    and the corrected call was then refused as "another space" (issue 26)."""
    space = _space_file(tmp_path, SPACE)
    out = tmp_path / "cal"
    argv = ["--space", str(space), "--workers", "1", "--out", str(out), "--trials", "1"]
    assert calibrate_main([*argv, "--duration", "0.0004"]) == 2
    assert "shorter than one control step" in capsys.readouterr().err and not out.exists()
    monkeypatch.setattr(calibrate, "run_study", lambda *args: None)      # enough: it opens
    monkeypatch.setattr(calibrate, "write_validation", lambda *args: None)
    assert calibrate_main([*argv, "--duration", "0.01"]) == 0
    assert (out / "study.log").stat().st_size > 0


def _journal(out: Path) -> list[bytes]:
    """The lines of a study.log of a study of SPACE with two finished trials."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    out.mkdir()
    storage = JournalStorage(JournalFileBackend(str(out / "study.log")))
    study = optuna.create_study(study_name=calibrate.STUDY_NAME, storage=storage)
    study.optimize(lambda t: t.suggest_float("a", 0.0, 1.0), n_trials=2)
    return (out / "study.log").read_bytes().splitlines(keepends=True)


@pytest.mark.parametrize("damage, words", [
    (lambda lines: lines[:-1] + [lines[-1][:-9]], "damaged at line"),          # a killed write
    (lambda lines: lines[:2] + [b"\xff\xfe{{{\n"] + lines[2:], "damaged at line 3"),
    (lambda lines: lines[:2] + [b'{"op_code": 99}\n'] + lines[2:], "damaged (AssertionError"),
    (lambda lines: lines[:2] + [b'{"op_code": 5}\n'] + lines[2:], "damaged (KeyError"),
])
@pytest.mark.usefixtures("study_extra")
def test_a_damaged_study_log_is_one_line_with_the_way_on(tmp_path, capsys, damage, words):
    out = tmp_path / "cal"
    (out / "study.log").write_bytes(b"".join(damage(_journal(out))))
    code = calibrate_main(["--space", str(_space_file(tmp_path, SPACE)), "--trials", "1",
                           "--workers", "1", "--out", str(out)])
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert code == 2 and len(err) == 1 and words in err[0], err
    assert "move it away to start the study afresh" in err[0] and str(out / "cache") in err[0]


@pytest.mark.usefixtures("study_extra")
def test_a_second_calibrate_into_the_same_out_says_so(tmp_path, capsys):
    import fcntl

    out = tmp_path / "cal"
    out.mkdir()
    with (out / ".lock").open("a+") as f:                    # as a running calibrate holds it
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        f.write("a calibrate (pid 1)\n")
        f.flush()
        code = calibrate_main(["--space", str(_space_file(tmp_path, SPACE)), "--trials", "1",
                               "--workers", "1", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "in use by a calibrate (pid 1)" in err, err
    assert sorted(p.name for p in out.iterdir()) == [".lock"]
