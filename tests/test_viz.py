"""The Rerun recording read back with Rerun's own reader, the live chunks, the figures'
grid, and MuJoCo's viewer (headless, where Xvfb exists)."""

import os
import shutil
import subprocess
import sys
import time

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from hdsim import REPO_ROOT
from hdsim.config import load_config
from hdsim.sim.simulator import CHUNK_S, simulate
from hdsim.thesis import THESIS
from hdsim.viz.figures import _bars, grid_of
from hdsim.viz.recording import HISTOGRAM_PERIOD_S, TIMELINE, layout, log_run, open_recording

METHODS = ["fuzzy-wavelet", "fuzzy-fourier", "pi", "sanner-wavelet"]
DURATION_S = 1.2


@pytest.fixture(scope="module")
def config():
    return load_config(sim={"duration": DURATION_S})


@pytest.fixture(scope="module")
def runs(config):
    return {m: simulate(config, m) for m in METHODS}


@pytest.fixture(scope="module")
def rrd(tmp_path_factory, config, runs):
    path = tmp_path_factory.mktemp("rec") / "compare.rrd"
    rec = open_recording("save", None, path, METHODS, config, "compare")
    for m, run in runs.items():
        log_run(rec, run, m, THESIS.get(m))
    rec.flush()
    del rec
    return path


def _columns(chunk) -> dict:
    batch = chunk.to_record_batch()
    return {f.name: batch.column(i) for i, f in enumerate(batch.schema)}


def _flat(column) -> np.ndarray:
    """Every number in a (nested) Arrow list column."""
    arr = column.combine_chunks() if hasattr(column, "combine_chunks") else column
    while pa.types.is_list(arr.type) or pa.types.is_large_list(arr.type) or \
            pa.types.is_fixed_size_list(arr.type) or pa.types.is_struct(arr.type):
        arr = arr.flatten() if not pa.types.is_struct(arr.type) else arr.field(0)
    return np.asarray(arr.to_numpy(zero_copy_only=False), float)


@pytest.fixture(scope="module")
def store(rrd):
    reader = RrdReader(rrd)
    data = {}
    for chunk in reader.stream().to_chunks():
        data.setdefault(chunk.entity_path, []).append(_columns(chunk))
    blueprints = reader.blueprints()
    bp_chunks = [_columns(c) for b in blueprints for c in reader.stream(store=b).to_chunks()]
    return data, blueprints, bp_chunks, reader


def _origins(bp_chunks) -> list[str]:
    return [str(v) for cols in bp_chunks for v in _flat_strings(cols.get("ViewBlueprint:space_origin"))]


def _flat_strings(column):
    if column is None:
        return []
    arr = column
    while pa.types.is_list(arr.type) or pa.types.is_large_list(arr.type):
        arr = arr.flatten()
    return arr.to_pylist()


def test_one_blueprint_named_recording(store):
    data, blueprints, bp_chunks, reader = store
    assert len(blueprints) == 1 and len(reader.recordings()) == 1
    roots = [c for c in bp_chunks if "ViewportBlueprint:root_container" in c]
    assert len(roots) == 1                                   # sent once
    names = [v for cols in data.get("/__properties", []) for v in
             _flat_strings(cols.get("RecordingInfo:name"))]
    assert names == ["compare"]


def test_every_view_has_its_entities_and_empty_views_are_left_out(store):
    data, _, bp_chunks, _ = store
    origins = _origins(bp_chunks)
    assert origins
    for origin in origins:
        under = [p for p in data if p == origin or p.startswith(origin.rstrip("/") + "/")]
        assert under, f"the blueprint shows {origin}, the recording has nothing there"
    assert not any(o.startswith("/pi/") and o.rsplit("/", 1)[-1] in ("nodes", "ring", "histogram",
                                                                      "friction") for o in origins)
    assert not any(o == f"/fuzzy-fourier/motor_{j}/ring" for o in origins for j in (1, 2))
    for m in METHODS:
        for j in (1, 2):                                     # both motors, side by side
            assert f"/{m}/motor_{j}/error" in origins and f"/{m}/motor_{j}/u" in origins
        assert f"/{m}/about" in origins and f"/{m}/arm" in origins and f"/{m}/tip_error" in origins


def test_both_motors_logged_with_u_and_m(store, runs):
    data, *_ = store
    for m, run in runs.items():
        for j in (1, 2):
            e = np.concatenate([_flat(c["Scalars:scalars"]) for c in data[f"/{m}/motor_{j}/error/e"]
                                if "Scalars:scalars" in c])
            np.testing.assert_array_equal(e, run.series["e_counts"][::5, j - 1])
            assert f"/{m}/motor_{j}/u/u" in data and f"/{m}/motor_{j}/u/m" in data


def test_histogram_bins_are_the_networks_grid_in_degrees(store, config):
    data, *_ = store
    expected = {"fuzzy-wavelet": 360 / 2 ** (config.network.levels - 1),
                "sanner-wavelet": 360 / config.network.grid_nodes_per_level}
    for m, spacing in expected.items():
        cols = [c for c in data[f"/{m}/motor_1/histogram"] if "BarChart:abscissa" in c]
        assert len(cols) == 1 and TIMELINE not in cols[0]     # the bins logged once, static
        for c in cols:
            for row, widths in zip(c["BarChart:abscissa"].to_pylist(), c["BarChart:widths"].to_pylist(),
                                   strict=True):
                x = np.array(row[0]["buffer"])                  # a tensor: bin centres, deg
                np.testing.assert_allclose(x, np.arange(len(x)) * spacing, atol=1e-9)
                assert len(x) == round(360 / spacing)
                np.testing.assert_allclose(widths, spacing)
    assert layout(config, "fuzzy-fourier").network == "harmonics"


def test_histograms_are_each_seconds_active_nodes_sent_in_columns(store, runs, config):
    """Per motor, a row of bar heights a simulated second (the snapshots' active nodes per
    bin of the grid, or per harmonic), all of a run's rows in one column: one chunk."""
    data, *_ = store
    for m, run in runs.items():
        lay = layout(config, m)
        if lay.network == "none":
            assert f"/{m}/motor_1/histogram" not in data
            continue
        every = round(HISTOGRAM_PERIOD_S / (run.snapshots[1]["t_s"] - run.snapshots[0]["t_s"]))
        shown = run.snapshots[::every]
        for j in (1, 2):
            chunks = [c for c in data[f"/{m}/motor_{j}/histogram"] if "BarChart:values" in c]
            assert len(chunks) == 1, m
            t = np.array(chunks[0][TIMELINE].to_pylist()) / 1e9 if \
                pa.types.is_integer(chunks[0][TIMELINE].type) else \
                np.array([v.total_seconds() for v in chunks[0][TIMELINE].to_pylist()])
            np.testing.assert_allclose(t, [sn["t_s"] for sn in shown], atol=1e-9)
            for row, sn in zip(chunks[0]["BarChart:values"].to_pylist(), shown, strict=True):
                a = sn["active"][j - 1]
                if lay.network == "positions":
                    grid = np.array(lay.grid_deg)
                    want = np.bincount(np.searchsorted(grid, np.round(run.node_position_deg[a], 9)),
                                       minlength=len(grid))
                else:
                    want = np.bincount(run.node_level[a], minlength=lay.harmonics + 1)[1:]
                assert row[0]["shape"] == [len(want)]
                np.testing.assert_array_equal(row[0]["buffer"], want)


def test_no_nan_position_is_logged(store):
    data, *_ = store
    checked = 0
    for path, chunks in data.items():
        for cols in chunks:
            for name in ("Points2D:positions", "LineStrips2D:strips"):
                if name in cols:
                    values = _flat(cols[name])
                    assert np.isfinite(values).all(), path
                    checked += len(values)
    assert checked > 0


def test_live_chunks_give_the_same_run_bit_for_bit(config):
    seen = []
    live = simulate(config, "fuzzy-wavelet", on_chunk=lambda run: seen.append(len(run.t_s)))
    whole = simulate(config, "fuzzy-wavelet")
    chunk = round(CHUNK_S / config.sim.ctrl_dt)
    assert seen == list(range(chunk, len(whole.t_s), chunk)) and seen
    for name, values in whole.series.items():
        np.testing.assert_array_equal(live.series[name], values, err_msg=name)
    np.testing.assert_array_equal(live.estimate_V, whole.estimate_V)


def test_figure_grid_is_the_networks_grid(runs, config):
    grid, spacing = grid_of(runs["fuzzy-wavelet"])
    assert spacing == pytest.approx(360 / 2 ** (config.network.levels - 1))
    assert grid_of(runs["sanner-wavelet"])[1] == pytest.approx(7.5)


def test_view_refuses_without_a_display():
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run([sys.executable, "-m", "hdsim", "view", "--controller", "pi"],
                          capture_output=True, text=True, cwd=REPO_ROOT, env=env, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "no display" in proc.stderr


@pytest.mark.skipif(shutil.which("Xvfb") is None or shutil.which("import") is None,
                    reason="needs Xvfb and ImageMagick (not in CI)")
def test_view_runs_in_mujocos_viewer_under_xvfb(tmp_path):
    display = ":91"
    xvfb = subprocess.Popen(["Xvfb", display, "-screen", "0", "1024x768x24"],
                            stderr=subprocess.DEVNULL)
    env = dict(os.environ, DISPLAY=display)
    try:
        time.sleep(2)
        view = subprocess.Popen([sys.executable, "-m", "hdsim", "view", "--controller", "pi"],
                                cwd=REPO_ROOT, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        from PIL import Image

        started = view.stdout.readline()                     # once the loop runs (it compiles first)
        assert "running at real time" in started, view.stderr.read()
        frames = []
        try:
            for i in range(2):
                time.sleep(2)
                shot = tmp_path / f"view{i}.png"
                subprocess.run(["import", "-window", "root", str(shot)], env=env, check=True)
                frames.append(np.asarray(Image.open(shot).convert("RGB"), float))
            assert view.poll() is None, view.stderr.read()
        finally:
            view.terminate()
            try:
                view.wait(timeout=60)
            except subprocess.TimeoutExpired:      # stuck in the window system: leave nothing behind
                view.kill()
                view.wait()
        assert frames[0].std() > 5.0                         # a scene, not a black window
        assert np.abs(frames[1] - frames[0]).max() > 0       # the arm moves between the shots
    finally:
        xvfb.terminate()
        xvfb.wait()


def test_envelope_keeps_every_columns_extremes_in_time_order():
    from hdsim.viz.figures import envelope

    rng = np.random.default_rng(3)
    t = np.arange(120_001) * 1e-3
    y = np.cumsum(rng.normal(size=t.size))
    te, ye = envelope(t, y, columns=500)
    assert len(te) <= 2 * 500 + 2 and np.all(np.diff(te) > 0)
    assert (te[0], te[-1], ye[0], ye[-1]) == (t[0], t[-1], y[0], y[-1])
    assert set(zip(te, ye, strict=True)) <= set(zip(t, y, strict=True))            # samples, none made up
    run = -(-t.size // 500)
    for k in range(0, 500, 37):                          # each column's min and max are drawn
        chunk = slice(k * run, (k + 1) * run)
        inside = (te >= t[chunk][0]) & (te <= t[chunk][-1])
        assert ye[inside].min() == y[chunk].min() and ye[inside].max() == y[chunk].max()
    short = np.arange(10.0)
    assert envelope(short, short, columns=500)[1] is short


def test_histogram_bars_are_those_of_ax_bar():
    """The histograms' bars, one collection per level, are ax.bar's rectangles for the bins
    of non-zero height (corners to 1e-12), and the axes get the same limits."""
    import matplotlib.pyplot as plt

    x = np.arange(0.0, 360.0, 7.5)
    heights = np.random.default_rng(0).integers(0, 3, len(x)).astype(float)
    bottom = np.random.default_rng(1).integers(0, 4, len(x)).astype(float)
    fig, (ours, theirs) = plt.subplots(1, 2)
    _bars(ours, x, heights, bottom, 7.5, "red", "level 0")
    theirs.bar(x, heights, width=7.5, bottom=bottom, align="center")
    got = sorted(tuple(np.round(p.vertices[:4].min(0), 12)) + tuple(np.round(p.vertices[:4].max(0), 12))
                 for p in ours.collections[0].get_paths())
    want = sorted(tuple(np.round(r.get_bbox().min, 12)) + tuple(np.round(r.get_bbox().max, 12))
                  for r in theirs.patches if r.get_height() > 0)
    assert got == want and len(got) == int((heights > 0).sum())
    assert np.allclose(ours.get_ylim(), theirs.get_ylim()) and np.allclose(ours.get_xlim(), theirs.get_xlim())
    assert ours.collections[0].get_label() == "level 0"
    plt.close(fig)


def test_spawn_without_a_display_records_to_file_at_once(tmp_path, monkeypatch, capsys):
    """A headless --rerun spawn waited 28 s for a viewer that could not open and left it
    defunct (issue 26): without a display none is spawned."""
    import rerun as rr

    spawned = []
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(rr.RecordingStream, "spawn", lambda self, **kw: spawned.append(kw))
    t0 = time.monotonic()
    rec = open_recording("spawn", None, tmp_path / "run.rrd", ["pi"], load_config(), "t")
    assert time.monotonic() - t0 < 3 and not spawned and rec is not None
    out = capsys.readouterr().out.splitlines()
    assert out == ["rerun: no display to open a viewer on (DISPLAY and WAYLAND_DISPLAY unset); "
                   "recording to file only"]


def test_a_viewer_that_exits_at_once_is_reaped_and_not_waited_for(tmp_path, monkeypatch, capsys):
    import rerun as rr

    from hdsim.viz import viewer_process

    pids = []

    def spawn(self, **kwargs):          # as rerun's: a child Python's subprocess does not track
        pids.append(os.spawnv(os.P_NOWAIT, "/bin/sh", ["sh", "-c", "exit 3"]))

    monkeypatch.setattr(viewer_process, "has_display", lambda: True)
    monkeypatch.setattr(rr.RecordingStream, "spawn", spawn)
    monkeypatch.setattr(viewer_process, "DEFAULT_URL", "rerun+http://127.0.0.1:9/proxy")  # nothing there
    t0 = time.monotonic()
    open_recording("spawn", None, tmp_path / "run.rrd", ["pi"], load_config(), "t")
    assert time.monotonic() - t0 < viewer_process.SPAWN_WAIT_S / 2
    assert "the viewer exited at once (exit code 3)" in capsys.readouterr().out
    with pytest.raises(ChildProcessError):                  # reaped: nothing defunct
        os.waitpid(pids[0], os.WNOHANG)


def test_figures_of_methods_without_positions_warn_of_nothing_and_draw(tmp_path):
    """A node count of methods without a network asks for no legend (matplotlib's "No artists
    with labels" warning); a velocity network's nodes without a position (NaN) stay off the
    histogram's grid instead of making its axis NaN."""
    import warnings
    from types import SimpleNamespace

    from hdsim.viz.figures import node_counts, node_histograms

    active = np.ones((2, 3), bool)
    run = SimpleNamespace(snapshots=[{"t_s": 0.0, "active": active}],
                          node_position_deg=np.array([0.0, 180.0, np.nan]), node_level=np.array([0, 1, 0]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        node_counts({"pi": SimpleNamespace(node_position_deg=None)}, tmp_path / "n.png")
        node_histograms(run, "fuzzy-wavelet-velocity", tmp_path / "h.png")
    assert (tmp_path / "n.png").stat().st_size and (tmp_path / "h.png").stat().st_size


def test_pi_summary_of_close_values_draws_without_a_layout_warning(tmp_path):
    """A PI index near the thesis's (a short PI-only compare: 223 against 209) put the bar
    labels above a narrow log axis, and matplotlib warned 'Tight layout not applied' on the
    terminal of a normal run."""
    import warnings

    from hdsim.viz.figures import pi_summary

    rows = [{"method": "pi", "seed": 0, "motor": m, "pi_index": v} for m, v in ((1, 222.9), (2, 222.5))]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pi_summary(rows, ["pi"], {"pi": (208.79, None)}, tmp_path / "pi.png")
    assert (tmp_path / "pi.png").stat().st_size > 0
