"""The Rerun recording of runs, with one blueprint that reads without clicking.

One tab per method: what the method is and its scores (text), the arm seen from above
with the reference path drawn over the tip's path and the tip error in mm, and motors 1
and 2 side by side, each with its tracking error, active nodes (the thesis's levels as
dotted lines), the parts of u, the active nodes on a ring (a circle per level, angle =
position over one motor revolution), their histogram in degrees on the network's own
grid, and the learned f̂_p against the true f_p on fixed axes. Views a method cannot fill
(no network; Fourier nodes have no position) are left out. Colours belong to quantities,
the same in every tab. ``RunLogger`` logs a run as it grows, so the same code serves the
saved file and a viewer watching a run live.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb

from hdsim.catalog import CONTROLLERS, describe, network_nodes
from hdsim.config import Config
from hdsim.controllers.python_api import folder_name, is_python_controller
from hdsim.plant import Plant
from hdsim.sim.metrics import motor_metrics
from hdsim.sim.simulator import ARM_BODIES, Run
from hdsim.viz.colors import COLOR, LEVEL_COLORS
from hdsim.viz.viewer_process import viewer_sink

SERIES_STEP = 5                 # samples per logged point of the time series (200 Hz)
HISTOGRAM_PERIOD_S = 1.0        # a histogram and an f̂_p curve every simulated second
REFERENCE_DOT_S = 1.0           # spacing of the dots of a thesis reference level
TIMELINE = "sim_time"


@dataclass(frozen=True)
class Layout:
    """What a method's tab can show: its network's kind and the grids it lives on."""

    network: str                    # "none", "positions" or "harmonics"
    levels: int = 0
    grid_deg: tuple = ()            # the positions nodes can take, deg
    spacing_deg: float = 0.0        # bin width of the histogram, deg
    per_level: tuple = ()           # nodes a level can hold
    harmonics: int = 0


def layout(config: Config, method: str) -> Layout:
    """From the catalog's description of ``method``, without building it."""
    if is_python_controller(method):
        return Layout("none")                  # a Python controller shows no network
    basis = network_nodes(method, config)
    if basis is None:
        return Layout("none")
    if not basis.positioned:
        return Layout("harmonics", harmonics=int(basis.level.max()))
    grid = np.unique(np.round(basis.position_deg, 9))
    spacing = float(np.min(np.diff(grid))) if len(grid) > 1 else 360.0
    return Layout("positions", levels=int(basis.level.max()) + 1, grid_deg=tuple(grid),
                  spacing_deg=spacing, per_level=tuple(np.bincount(basis.level)))


# ---------------------------------------------------------------------------- blueprint

def _series_view(origin: str, name: str, duration: float) -> rrb.TimeSeriesView:
    """The whole run on the x axis (a live run fills it from the left)."""
    whole = rr.TimeRange(start=rrb.TimeRangeBoundary.absolute(seconds=0.0),
                         end=rrb.TimeRangeBoundary.absolute(seconds=duration))
    return rrb.TimeSeriesView(origin=origin, name=name, axis_x=rrb.TimeAxis(view_range=whole),
                              plot_legend=rrb.PlotLegend(visible=True, corner="RightTop"))


def _motor_column(m: str, j: int, lay: Layout, duration: float) -> rrb.Vertical:
    base = f"/{m}/motor_{j}"
    views = [_series_view(f"{base}/error", f"motor {j}: tracking error e (counts)", duration)]
    if lay.network != "none":
        views.append(_series_view(f"{base}/nodes", f"motor {j}: active nodes", duration))
    views.append(_series_view(f"{base}/u", f"motor {j}: u and its parts (V)" if lay.network != "none"
                              else f"motor {j}: u (V)", duration))
    if lay.network == "positions":
        r = _ring_radius(lay.levels - 1) + 1.6
        views.append(rrb.Horizontal(
            rrb.Spatial2DView(origin=f"{base}/ring", name=f"motor {j}: nodes, ring = level",
                              visual_bounds=rrb.VisualBounds2D(x_range=(-r - 2.5, r), y_range=(-r, r)),
                              background=(20, 20, 20)),
            rrb.BarChartView(origin=f"{base}/histogram",
                             name=f"motor {j}: nodes per {lay.spacing_deg:g}° (deg)",
                             plot_legend=rrb.PlotLegend(visible=False)),
            column_shares=[1, 1.4]))
    elif lay.network == "harmonics":
        views.append(rrb.BarChartView(origin=f"{base}/histogram",
                                      name=f"motor {j}: active terms per harmonic n (cos + sin)",
                                      plot_legend=rrb.PlotLegend(visible=False)))
    if lay.network != "none":
        views.append(rrb.Spatial2DView(
            origin=f"{base}/friction", name=f"motor {j}: learned f̂_p against true f_p",
            visual_bounds=rrb.VisualBounds2D(x_range=(-45.0, 470.0),
                                             y_range=(-FRICTION_H - 12, 30.0)),
            background=(20, 20, 20)))
    shares = [0.9] * len(views)
    u_row = 2 if lay.network != "none" else 1
    shares[u_row] = 1.3                  # room for the legend of u, u_k, u_a, u_sl, m
    if lay.network == "positions":
        shares[-2] = 1.6
    if lay.network != "none":
        shares[-1] = 1.4
    return rrb.Vertical(*views, row_shares=shares, name=f"motor {j}")


def blueprint(layouts: dict[str, Layout], arm_bounds: tuple, duration: float,
              active: str | None = None) -> rrb.Blueprint:
    """Per method a tab: about + arm + tip error on the left, motors 1 and 2 beside it;
    ``active`` names the tab shown first (default: the first)."""
    (x0, x1), (y0, y1) = arm_bounds
    tabs = []
    for name, lay in layouts.items():
        m = folder_name(name)                  # entity paths: a Python controller's spec holds / and :
        left = rrb.Vertical(
            rrb.TextDocumentView(origin=f"/{m}/about", name=f"{name}: what it is, how it scores"),
            rrb.Spatial2DView(origin=f"/{m}/arm", name="arm from above (mm): reference over tip path",
                              visual_bounds=rrb.VisualBounds2D(x_range=(x0, x1), y_range=(y0, y1)),
                              background=(20, 20, 20)),
            _series_view(f"/{m}/tip_error", "tip error (mm)", duration),
            row_shares=[1.1, 1.6, 0.8])
        tabs.append(rrb.Horizontal(left, _motor_column(m, 1, lay, duration),
                                   _motor_column(m, 2, lay, duration),
                                   column_shares=[0.9, 1.3, 1.3], name=name))
    tab = list(layouts).index(active) if active else 0
    return rrb.Blueprint(rrb.Tabs(*tabs, active_tab=tab),
                         rrb.TimePanel(state="collapsed"),
                         rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
                         auto_layout=False, auto_views=False)


def arm_bounds(config: Config) -> tuple:
    """x and y range (mm, y up drawn as −y) around the arm at rest, with room to move."""
    plant = Plant(config.plant, config.friction, config.sim)
    plant.reset(np.random.default_rng(0))
    xy = np.array([plant.data.xpos[plant.model.body(b).id][:2] for b in ARM_BODIES]) * 1e3
    lo, hi = xy.min(0), xy.max(0)
    pad = 0.35 * float(max(hi - lo))
    return (lo[0] - pad, hi[0] + pad), (-hi[1] - pad, -lo[1] + pad)


def open_recording(mode: str, url: str | None, path: Path | None, methods: list[str],
                   config: Config, name: str) -> rr.RecordingStream | None:
    """A recording stream named ``name`` writing to ``path`` (save) and/or a viewer (spawn,
    connect), its blueprint sent once, to every sink, as the default and the active one (a
    viewer restores the blueprint it last showed for the application otherwise)."""
    if mode == "off":
        return None
    rec = rr.RecordingStream("hdsim")
    sinks = []
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        sinks.append(rr.FileSink(str(path)))
    if mode in ("spawn", "connect"):
        sink = viewer_sink(rec, mode, url)
        sinks += [sink] if sink is not None else []
    if not sinks:
        return None
    bp = blueprint({m: layout(config, m) for m in methods}, arm_bounds(config), config.sim.duration)
    rec.set_sinks(*sinks)
    rec.send_blueprint(bp, make_active=True, make_default=True)  # over one the viewer kept from before
    rec.send_recording_name(name)
    return rec


# ---------------------------------------------------------------------------- logging

def log_run(rec: rr.RecordingStream, run: Run, method: str,
            thesis: tuple[float, float | None] | None = None) -> None:
    """Log one whole run under /<method>/."""
    RunLogger(rec, method, thesis).update(run)


class RunLogger:
    """Logs a Run under /<method>/, each call only what the Run gained since the last."""

    def __init__(self, rec: rr.RecordingStream, method: str,
                 thesis: tuple[float, float | None] | None = None):
        self.rec, self.method, self.thesis = rec, method, thesis
        self.path = folder_name(method)        # the method's entity path
        self.samples = self.snaps = self.frames = 0
        self.layout: Layout | None = None

    def update(self, run: Run) -> None:
        if self.layout is None:
            self.layout = layout(run.config, self.method)
            self._static(run, self.layout)
        lay = self.layout
        k0, k1 = self.samples, len(run.t_s)
        idx = np.arange(-(-k0 // SERIES_STEP) * SERIES_STEP, k1, SERIES_STEP)
        for j in (1, 2):
            self._series(run, j, idx, lay)
            if lay.network != "none":
                self._network(run, j, lay)
        self._arm(run)
        self._about(run)
        self.samples = k1
        self.snaps = len(run.snapshots)
        self.frames = len(run.arm_t_s) if run.arm_t_s is not None else 0
        self.rec.flush()

    # -- once per run
    def _static(self, run: Run, lay: Layout) -> None:
        rec, m = self.rec, self.path
        lines = {"error/e": ("e", "e", 1.0), "u/u": ("u", "u", 3.0), "u/m": ("m", "m", 1.0)}
        if lay.network != "none":
            lines |= {"u/u_k": ("u_k", "u_k", 1.0), "u/u_a": ("u_a", "u_a", 1.0),
                      "u/u_sl": ("u_sl", "u_sl (m = 0)", 1.0)}
        for j in (1, 2):
            base = f"/{m}/motor_{j}"
            for key, (quantity, name, width) in lines.items():
                rec.log(f"{base}/{key}", rr.SeriesLines(colors=[COLOR[quantity]], names=[name],
                                                        widths=[width]), static=True)
            if lay.network != "none":
                rec.log(f"{base}/nodes/n", rr.SeriesLines(colors=[COLOR["nodes"]],
                                                          names=["active nodes"], widths=[1.5]),
                        static=True)
            self._reference_levels(run, base, lay)
            if lay.network == "positions":
                self._ring_frame(run, f"{base}/ring", lay)
            if lay.network != "none" and run.final_estimates:
                self._friction_frame(run.final_estimates[j - 1]["f_true_V"], f"{base}/friction")
        rec.log(f"/{m}/tip_error", rr.SeriesLines(colors=[COLOR["e"]], names=["|tip − reference| (mm)"]),
                static=True)
        rec.log(f"/{m}/arm/legend", rr.Points2D(_legend_xy(run), radii=[2.5, 2.5],
                                                colors=[COLOR["tip_path"], COLOR["reference"]],
                                                labels=["tip path", "reference path"],
                                                show_labels=True), static=True)

    def _reference_levels(self, run: Run, base: str, lay: Layout) -> None:
        """The thesis's levels as dotted lines: ±RMS error = ±√PI (eq 52), mean nodes."""
        if self.thesis is None:
            return
        pi, nodes = self.thesis
        t = np.arange(0.0, run.config.sim.duration + 1e-9, REFERENCE_DOT_S)
        rms = math.sqrt(pi)
        lines = [(f"{base}/error/thesis_hi", rms, f"thesis +RMS {rms:.1f}"),
                 (f"{base}/error/thesis_lo", -rms, f"thesis −RMS {rms:.1f}")]
        if nodes is not None and lay.network != "none":
            lines.append((f"{base}/nodes/thesis", nodes, f"thesis {nodes:g}"))
        for path, level, name in lines:
            self.rec.log(path, rr.SeriesPoints(colors=[COLOR["thesis"]], markers=["circle"],
                                               marker_sizes=[1.5], names=[name]), static=True)
            self.rec.send_columns(path, [rr.TimeColumn(TIMELINE, duration=t)],
                                  rr.Scalars.columns(scalars=np.full(len(t), level)))

    def _ring_frame(self, run: Run, path: str, lay: Layout) -> None:
        """A circle per level with its label, ticks and labels every 45°, every slot a node
        can take as a faint dot."""
        rec = self.rec
        a = np.linspace(0.0, 2 * math.pi, 181)
        radii = [_ring_radius(j) for j in range(lay.levels)]
        rec.log(f"{path}/levels", rr.LineStrips2D(
            [np.stack([r * np.cos(a), -r * np.sin(a)], -1) for r in radii],
            colors=[_dim(LEVEL_COLORS[j % 10]) for j in range(lay.levels)], radii=0.03,
            draw_order=1.0), static=True)
        r_out = radii[-1] + 0.7
        ticks = np.deg2rad(np.arange(0, 360, 45))
        rec.log(f"{path}/ticks", rr.LineStrips2D(
            [[[0.4 * math.cos(t), -0.4 * math.sin(t)], [r_out * math.cos(t), -r_out * math.sin(t)]]
             for t in ticks], colors=[COLOR["axis"]], radii=0.02, draw_order=0.5), static=True)
        r_lab = r_out + 0.6
        rec.log(f"{path}/tick_labels", rr.Points2D(
            np.stack([r_lab * np.cos(ticks), -r_lab * np.sin(ticks)], -1), radii=0.01,
            colors=[COLOR["axis"]], labels=[f"{d}°" for d in range(0, 360, 45)], show_labels=True),
            static=True)
        x_lab, y_top = -radii[-1] - 2.6, -radii[-1]
        step = 2 * radii[-1] / max(1, lay.levels - 1)
        rec.log(f"{path}/level_labels", rr.Points2D(
            [[x_lab, y_top + j * step] for j in range(lay.levels)], radii=0.25,
            colors=[LEVEL_COLORS[j % 10] for j in range(lay.levels)],
            labels=[f"j={j}" for j in range(lay.levels)], show_labels=True), static=True)
        xy = _ring_xy(run, lay)
        rec.log(f"{path}/slots", rr.Points2D(xy, radii=0.06, colors=[COLOR["slot"]], draw_order=2.0),
                static=True)

    def _friction_frame(self, f_true: np.ndarray, path: str) -> None:
        """Axes 0–360° × volts with ticks and labels, the legend, the true f_p."""
        lo, hi = _friction_range(f_true)
        rec = self.rec
        box = [[0, 0], [360, 0], [360, -FRICTION_H], [0, -FRICTION_H], [0, 0]]
        xt = np.arange(0, 361, 90)
        yt = _nice_ticks(lo, hi)
        rec.log(f"{path}/axes", rr.LineStrips2D(
            [box] + [[[x, 0], [x, 4]] for x in xt] + [[[0, _fy(v, lo, hi)], [-4, _fy(v, lo, hi)]]
                                                      for v in yt],
            colors=[COLOR["axis"]], radii=0.6, draw_order=0.5), static=True)
        zero = _fy(0.0, lo, hi)
        rec.log(f"{path}/zero", rr.LineStrips2D([[[0, zero], [360, zero]]], colors=[(60, 60, 60)],
                                                radii=0.4, draw_order=0.4), static=True)
        rec.log(f"{path}/x_labels", rr.Points2D([[x, 12] for x in xt], radii=0.1, colors=[COLOR["axis"]],
                                                labels=[f"{x}°" for x in xt], show_labels=True),
                static=True)
        rec.log(f"{path}/y_labels", rr.Points2D([[-22, _fy(v, lo, hi)] for v in yt], radii=0.1,
                                                colors=[COLOR["axis"]],
                                                labels=[f"{v:g} V" for v in yt], show_labels=True),
                static=True)
        rec.log(f"{path}/legend", rr.Points2D([[415, -FRICTION_H + 20], [415, -FRICTION_H + 50]],
                                              radii=2.5, colors=[COLOR["f_true"], COLOR["f_hat"]],
                                              labels=["f_p (true)", "f̂_p (learned)"],
                                              show_labels=True), static=True)
        deg = np.linspace(0.0, 360.0, len(f_true), endpoint=False)
        rec.log(f"{path}/true", rr.LineStrips2D([np.stack([deg, _fy(f_true, lo, hi)], -1)],
                                                colors=[COLOR["f_true"]], radii=1.2, draw_order=3.0),
                static=True)

    # -- as the run grows
    def _series(self, run: Run, j: int, idx: np.ndarray, lay: Layout) -> None:
        if not len(idx):
            return
        rec, base = self.rec, f"/{self.path}/motor_{j}"
        s = {k: v[idx, j - 1] for k, v in run.series.items()}
        index = [rr.TimeColumn(TIMELINE, duration=run.t_s[idx])]
        cols = {"error/e": s["e_counts"], "u/u": s["u_V"], "u/m": s["m"]}
        if lay.network != "none":
            cols |= {"nodes/n": s["n_nodes"], "u/u_k": s["u_k_V"], "u/u_a": s["u_a_V"],
                     "u/u_sl": (1.0 - s["m"]) * s["u_sl_V"]}      # eq (24): what u_sl adds to u
        for key, values in cols.items():
            rec.send_columns(f"{base}/{key}", index, rr.Scalars.columns(scalars=values))

    def _network(self, run: Run, j: int, lay: Layout) -> None:
        snaps = run.snapshots[self.snaps:]
        if not snaps:
            return
        rec, base = self.rec, f"/{self.path}/motor_{j}"
        t = np.array([sn["t_s"] for sn in snaps])
        act = [sn["active"][j - 1] for sn in snaps]
        if lay.network == "positions":
            xy, level = _ring_xy(run, lay), run.node_level
            size = np.array([_ring_point_radius(lay, lv) for lv in level])
            lengths = np.array([int(a.sum()) for a in act])
            flat = np.concatenate([xy[a] for a in act]) if lengths.sum() else np.zeros((0, 2))
            lv = np.concatenate([level[a] for a in act]) if lengths.sum() else np.zeros(0, int)
            sz = np.concatenate([size[a] for a in act]) if lengths.sum() else np.zeros(0)
            rec.send_columns(f"{base}/ring/active", [rr.TimeColumn(TIMELINE, duration=t)],
                             rr.Points2D.columns(positions=flat, radii=sz,
                                                 colors=np.array(LEVEL_COLORS)[lv % 10])
                             .partition(lengths))
        period = run.snapshots[1]["t_s"] - run.snapshots[0]["t_s"] if len(run.snapshots) > 1 else 1.0
        every = max(1, int(round(HISTOGRAM_PERIOD_S / period)))
        shown = [(sn["t_s"], sn["active"][j - 1]) for i, sn in enumerate(snaps, start=self.snaps)
                 if i % every == 0]
        if shown:
            if not self.snaps:
                self._bars_frame(base, lay)
            if lay.network == "positions":   # nodes per bin of the grid
                grid = np.array(lay.grid_deg)
                counts = [np.bincount(np.searchsorted(grid, np.round(run.node_position_deg[a], 9)),
                                      minlength=len(grid)) for _, a in shown]
            else:                            # active terms per harmonic n = 1 … harmonics
                counts = [np.bincount(run.node_level[a], minlength=lay.harmonics + 1)[1:]
                          for _, a in shown]
            rec.send_columns(f"{base}/histogram",
                             [rr.TimeColumn(TIMELINE, duration=[t for t, _ in shown])],
                             [_bar_values(counts)])
        self._learned(run, j)

    def _bars_frame(self, base: str, lay: Layout) -> None:
        """The histogram's bins (abscissa, widths) and colour, logged once: only the bars'
        heights change with time."""
        chart = rr.BarChart
        if lay.network == "positions":
            x, widths = np.array(lay.grid_deg), np.full(len(lay.grid_deg), lay.spacing_deg)
        else:
            x, widths = np.arange(1, lay.harmonics + 1), np.ones(lay.harmonics)
        self.rec.log(f"{base}/histogram", [
            rr.components.TensorDataBatch(x).described(chart.descriptor_abscissa()),
            rr.components.LengthBatch(widths).described(chart.descriptor_widths()),
            rr.components.ColorBatch([COLOR["nodes"]]).described(chart.descriptor_color())],
            static=True)

    def _learned(self, run: Run, j: int) -> None:
        """f̂_p every second, clipped to the plotted range; a clipped curve turns red and its
        label gives the range it really spans."""
        if run.estimate_V is None or not run.final_estimates:
            return
        t = run.estimate_t_s
        new = t > (run.snapshots[self.snaps - 1]["t_s"] if self.snaps else -1.0)
        if not new.any():
            return
        f_true = run.final_estimates[j - 1]["f_true_V"]
        lo, hi = _friction_range(f_true)
        deg = np.linspace(0.0, 360.0, len(f_true), endpoint=False)
        strips, colors, flags = [], [], []
        for f in run.estimate_V[new, j - 1]:
            clipped = f.min() < lo or f.max() > hi
            strips.append(np.stack([deg, _fy(np.clip(f, lo, hi), lo, hi)], -1))
            colors.append(COLOR["f_clipped"] if clipped else COLOR["f_hat"])
            if clipped:
                flags.append(f"clipped: f̂_p spans {f.min():.3g} … {f.max():.3g} V")
        ones = np.ones(len(strips), int)
        base, index = f"/{self.path}/motor_{j}/friction", [rr.TimeColumn(TIMELINE, duration=t[new])]
        self.rec.send_columns(f"{base}/learned", index,
                              [*rr.LineStrips2D.columns(strips=strips).partition(ones),
                               *rr.LineStrips2D.columns(colors=colors).partition(ones)])
        shown = np.array([c == COLOR["f_clipped"] for c in colors], int)   # a flag where clipped
        self.rec.send_columns(f"{base}/flag", index,
                              rr.Points2D.columns(positions=np.tile([[180.0, -FRICTION_H - 4]],
                                                                    (len(flags), 1)).reshape(-1, 2),
                                                  labels=flags).partition(shown))
        if not self.snaps:
            self.rec.log(f"{base}/learned", rr.LineStrips2D.from_fields(radii=[1.0], draw_order=4.0),
                         static=True)
            self.rec.log(f"{base}/flag", rr.Points2D.from_fields(radii=[0.1], show_labels=True,
                                                                 colors=[COLOR["f_clipped"]]),
                         static=True)

    def _arm(self, run: Run) -> None:
        if run.arm_xyz_m is None or len(run.arm_xyz_m) <= self.frames:
            return
        rec, base = self.rec, f"/{self.path}/arm"
        frames = _plan(run.arm_xyz_m[self.frames:])
        ref = _plan(run.reference_tip_m[self.frames:])
        t = [rr.TimeColumn(TIMELINE, duration=run.arm_t_s[self.frames:])]
        ones = np.ones(len(frames), int)
        rec.send_columns(f"{base}/links", t, rr.LineStrips2D.columns(strips=list(frames)).partition(ones))
        rec.send_columns(f"{base}/joints", t, rr.Points2D.columns(positions=frames.reshape(-1, 2))
                         .partition(np.full(len(frames), frames.shape[1])))
        rec.send_columns(f"{base}/reference_tip", t, rr.Points2D.columns(positions=ref))
        if not self.frames:
            rec.log(f"{base}/links", rr.LineStrips2D.from_fields(colors=[COLOR["link"]], radii=[1.5],
                                                                draw_order=4.0), static=True)
            rec.log(f"{base}/joints", rr.Points2D.from_fields(colors=[COLOR["link"]], radii=[3.0],
                                                             draw_order=5.0), static=True)
            rec.log(f"{base}/reference_tip", rr.Points2D.from_fields(colors=[COLOR["reference"]],
                                                                    radii=[2.5], draw_order=6.0),
                    static=True)
        tip_all, ref_all = _plan(run.arm_xyz_m[:, 2]), _plan(run.reference_tip_m)
        rec.log(f"{base}/tip_path", rr.LineStrips2D([tip_all], colors=[COLOR["tip_path"]], radii=1.6,
                                                    draw_order=7.0), static=True)
        rec.log(f"{base}/reference_path", rr.LineStrips2D([ref_all], colors=[COLOR["reference"]],
                                                          radii=0.5, draw_order=8.0), static=True)
        err = np.linalg.norm(frames[:, 2] - ref, axis=1)
        rec.send_columns(f"/{self.path}/tip_error", t, rr.Scalars.columns(scalars=err))

    def _about(self, run: Run) -> None:
        metrics = [motor_metrics(run, j) for j in (1, 2)]
        pi_t, nodes_t = self.thesis if self.thesis else (None, None)

        def cell(v, d=1):
            return "—" if v is None or not math.isfinite(v) else f"{v:.{d}f}"

        about = describe(self.method).about if self.method in CONTROLLERS else ""
        text = (f"### {self.method}\n\n{about}\n\n"
                f"| after {run.duration:.0f} s | motor 1 | motor 2 | thesis |\n|---|---|---|---|\n"
                f"| PI index (mean e², counts²) | {cell(metrics[0]['pi_index'], 2)} | "
                f"{cell(metrics[1]['pi_index'], 2)} | {cell(pi_t, 2)} |\n"
                f"| nodes, mean of last 20 s | {cell(metrics[0]['avg_nodes_last20s'])} | "
                f"{cell(metrics[1]['avg_nodes_last20s'])} | {cell(nodes_t, 0)} |\n"
                f"| max abs e (counts) | {cell(metrics[0]['max_abs_e_counts'])} | "
                f"{cell(metrics[1]['max_abs_e_counts'])} | |\n"
                f"| time under sliding guard | {cell(100 * metrics[0]['sliding_fraction'])} % | "
                f"{cell(100 * metrics[1]['sliding_fraction'])} % | |\n")
        if self.layout.network != "none":
            text += (f"| f̂_p: error of the mean (V) | {cell(metrics[0]['f_hat_mean_error_V'], 3)} | "
                     f"{cell(metrics[1]['f_hat_mean_error_V'], 3)} | |\n"
                     f"| f̂_p: error of the ripple's shape (0 = learned) | "
                     f"{cell(metrics[0]['f_hat_shape_rel_rms'], 2)} | "
                     f"{cell(metrics[1]['f_hat_shape_rel_rms'], 2)} | |\n")
        if run.diverged:
            text += f"\n**diverged**: {run.diverged}\n"
        self.rec.log(f"/{self.path}/about", rr.TextDocument(text, media_type="text/markdown"),
                     static=True)


class _Rows:
    """An Arrow array as the component batch ``rr.ComponentColumn`` takes."""

    def __init__(self, array: pa.Array):
        self.array = array

    def as_arrow_array(self) -> pa.Array:
        return self.array


def _bar_values(rows: list[np.ndarray]) -> rr.ComponentColumn:
    """BarChart's values, one 1-D tensor a time, as one column for ``send_columns``: Rerun
    0.46's ``BarChart.columns`` and ``TensorDataBatch`` refuse more than one tensor ("Bar chart
    data should only be 1D", "Tensors do not support batches"), so each row is converted
    alone and the Arrow arrays joined."""
    tensors = pa.concat_arrays([rr.components.TensorDataBatch(r).as_arrow_array() for r in rows])
    return rr.ComponentColumn(rr.BarChart.descriptor_values(), _Rows(tensors))


# ---------------------------------------------------------------------------- geometry

FRICTION_H = 150.0   # height of the f̂_p plot in view units; the x axis is 0–360 (deg)


def _ring_radius(j: int) -> float:
    return 1.5 + j


def _ring_point_radius(lay: Layout, j: int) -> float:
    """Coarse nodes (wide support) big, fine ones small, never covering their neighbours."""
    step = 2 * math.pi / lay.per_level[j]
    return min(0.42 - 0.03 * j, 0.45 * _ring_radius(j) * step)


def _ring_xy(run: Run, lay: Layout) -> np.ndarray:
    a = np.deg2rad(run.node_position_deg)
    r = np.array([_ring_radius(j) for j in run.node_level])
    return np.stack([r * np.cos(a), -r * np.sin(a)], -1)      # angle counter-clockwise from 0° right


def _friction_range(f_true: np.ndarray) -> tuple[float, float]:
    """The plotted (plausible) range of f̂_p, V: from −1× to 2× the largest |f_p|."""
    top = float(np.max(np.abs(f_true))) or 1.0
    return -top, 2.0 * top


def _fy(v, lo: float, hi: float):
    return -(np.asarray(v, float) - lo) / (hi - lo) * FRICTION_H


def _nice_ticks(lo: float, hi: float) -> np.ndarray:
    raw = (hi - lo) / 4
    step = 10 ** math.floor(math.log10(raw))
    step *= next(f for f in (1, 2, 2.5, 5, 10) if f * step >= raw)
    return np.arange(math.ceil(lo / step) * step, hi + 1e-9, step)


def _plan(xyz: np.ndarray) -> np.ndarray:
    """Top view in mm, y up (Rerun's 2D y axis points down)."""
    xyz = np.asarray(xyz)
    return np.stack([xyz[..., 0] * 1e3, -xyz[..., 1] * 1e3], -1)


def _legend_xy(run: Run) -> np.ndarray:
    xy = _plan(run.arm_xyz_m[0]) if run.arm_xyz_m is not None and len(run.arm_xyz_m) else np.zeros((1, 2))
    x0, y = xy[:, 0].min(), xy[:, 1].max() + 30
    return np.array([[x0, y], [x0 + 0.6 * (xy[:, 0].max() - x0), y]])


def _dim(c: tuple) -> tuple:
    return tuple(int(0.55 * v) for v in c)
