"""The thesis's figures 14–35 as PNG, plus the learned f̂_p against the true f_p."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hdsim.catalog import CONTROLLERS, network_nodes  # noqa: E402
from hdsim.controllers.python_api import folder_name  # noqa: E402
from hdsim.sim.io import atomic_write  # noqa: E402
from hdsim.sim.simulator import Run  # noqa: E402
from hdsim.viz.colors import COLOR as RECORDING_COLOR  # noqa: E402
from hdsim.viz.colors import LEVEL_COLORS as RECORDING_LEVEL_COLORS  # noqa: E402

HISTOGRAM_TIMES_S = (0, 20, 40, 60, 80, 100)
MOTOR = 0  # figures show motor 1, as the thesis shows one joint
REACH = float(np.exp(-2.0))  # a node "acts" where |Ψ_i| is at least this share of its peak (2σ of a Gaussian)
ENVELOPE_COLUMNS = 2000  # min/max pairs per line: about twice the pixel columns of a 9-inch axis at 110 dpi
COLOR = {k: tuple(c / 255 for c in v) for k, v in RECORDING_COLOR.items()}  # the recording's colours
LEVEL_COLOR = [tuple(c / 255 for c in v) for v in RECORDING_LEVEL_COLORS]


def _legend(ax) -> None:
    """Outside the axes, right: it hides no data, and matplotlib's "best" place would
    search every one of 120 000 points (docs/PERFORMANCE.md, "What was done for speed").
    None where nothing drawn has a label (a node count of methods without a network)."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))


def envelope(t: np.ndarray, y: np.ndarray, columns: int = ENVELOPE_COLUMNS):
    """(t, y) thinned for a line plot of far more points than pixels: in each of ``columns``
    equal runs of samples, the minimum and the maximum, in time order (with the first and
    last sample). Drawn, it covers the same pixels as every sample would, at a fraction of
    the drawing time; a series of at most 2·columns samples is returned as it is."""
    n = len(y)
    if n <= 2 * columns:
        return t, y
    run = -(-n // columns)
    padded = np.concatenate([y, np.full(run * columns - n, y[-1])]).reshape(columns, run)
    start = np.arange(columns)[:, None] * run
    picks = np.sort(np.hstack([start + np.argmin(padded, 1)[:, None],
                               start + np.argmax(padded, 1)[:, None]]), axis=1).ravel()
    picks = np.unique(np.concatenate([[0], np.minimum(picks, n - 1), [n - 1]]))
    return t[picks], y[picks]


def _save(fig, path: Path) -> None:
    atomic_write(path, lambda p: fig.savefig(p, format="png", dpi=110))
    plt.close(fig)


def tracking_errors(runs: dict[str, Run], path: Path, thesis: dict | None = None) -> None:
    """Figures 14, 24, 25, 27, 29, 32, 34: e (counts) of each method, the thesis's RMS error
    (√PI, eq 52) dashed."""
    fig, axes = plt.subplots(len(runs), 1, figsize=(9, 1.9 * len(runs) + 0.6), sharex=True,
                             squeeze=False)
    for ax, (name, run) in zip(axes[:, 0], runs.items(), strict=True):
        e = run.series["e_counts"][:, MOTOR]
        ax.plot(*envelope(run.t_s, e), lw=0.4, color=COLOR["e"], label="e")
        pi_t = (thesis or {}).get(name, (None, None))[0]
        if pi_t is not None:
            for sign in (1, -1):
                ax.axhline(sign * np.sqrt(pi_t), color="0.35", ls="--", lw=0.9,
                           label=f"thesis RMS ±{np.sqrt(pi_t):.1f}" if sign > 0 else None)
        ax.set_ylabel("e (counts)")
        ax.set_title(f"{name}, motor 1: PI = {np.mean(e**2):.2f}"
                     + (f" (thesis {pi_t:g})" if pi_t is not None else ""), fontsize=9)
        _legend(ax)
    axes[-1, 0].set_xlabel("t (s)")
    fig.tight_layout()
    _save(fig, path)


def node_counts(runs: dict[str, Run], path: Path, thesis: dict | None = None) -> None:
    """Figures 15, 26, 28, 30, 33, 35: active nodes of each network method, the thesis's mean
    of the last 20 s dashed in the method's colour."""
    fig, ax = plt.subplots(figsize=(9, 3.5))
    for i, (name, run) in enumerate(runs.items()):
        if run.node_position_deg is None:
            continue
        c = f"C{i}"
        ax.plot(*envelope(run.t_s, run.series["n_nodes"][:, MOTOR]), lw=0.9, color=c, label=name)
        nodes_t = (thesis or {}).get(name, (None, None))[1]
        if nodes_t is not None:
            ax.axhline(nodes_t, color=c, ls="--", lw=0.8, label=f"{name}, thesis {nodes_t:g}")
    ax.set_yscale("symlog", linthresh=10)
    ax.set_ylim(bottom=0)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("active nodes, motor 1")
    if not ax.lines:
        ax.text(0.5, 0.5, "no method here has a network", transform=ax.transAxes, ha="center")
    _legend(ax)
    fig.tight_layout()
    _save(fig, path)


def node_positions(run: Run, name: str, path: Path) -> None:
    """Figure 17: where nodes are over time."""
    fig, ax = plt.subplots(figsize=(9, 3.5))
    pos, level = run.node_position_deg, run.node_level
    kept = run.snapshots[::5]
    act = [sn["active"][MOTOR] for sn in kept]
    t = np.concatenate([np.full(a.sum(), sn["t_s"]) for a, sn in zip(act, kept, strict=True)])
    levels = int(level.max()) + 1
    cmap = matplotlib.colors.ListedColormap([LEVEL_COLOR[j % len(LEVEL_COLOR)] for j in range(levels)])
    dots = ax.scatter(t, np.concatenate([pos[a] for a in act]), s=2.5,
                      c=np.concatenate([level[a] for a in act]), cmap=cmap, vmin=-0.5,
                      vmax=levels - 0.5)
    fig.colorbar(dots, ax=ax, label="level j", pad=0.01, ticks=range(levels))
    ax.set_xlabel("t (s)")
    ax.set_ylabel("node position (deg)")
    ax.set_ylim(-5, 360)
    ax.set_yticks(np.arange(0, 361, 45))
    ax.set_title(f"{name}, motor 1: active node positions over time", fontsize=9)
    fig.tight_layout()
    _save(fig, path)


def grid_of(run: Run) -> tuple[np.ndarray, float]:
    """The positions the network's nodes can take (deg) and their spacing: the dyadic
    queue's finest level, or Sanner's uniform grid (7.5° for 48 per level). Nodes without a
    position (NaN: a velocity network's) are not on it."""
    pos = run.node_position_deg
    grid = np.unique(np.round(pos[np.isfinite(pos)], 9))
    return grid, float(np.min(np.diff(grid))) if len(grid) > 1 else 360.0


def _bars(ax, x, heights, bottom, width: float, color, label: str) -> None:
    """ax.bar(x, heights, width, bottom) for the bars of non-zero height, as one collection
    of rectangles: the same picture at a fraction of the time of a patch per bar (1440 bars
    in Sanner's histograms)."""
    keep = heights > 0
    x0, x1 = x[keep] - width / 2, x[keep] + width / 2
    y0, y1 = bottom[keep], bottom[keep] + heights[keep]
    corners = np.stack([np.column_stack(c) for c in ((x0, y0), (x0, y1), (x1, y1), (x1, y0))], 1)
    bars = matplotlib.collections.PolyCollection(corners, facecolors=color, edgecolors="none",
                                                 label=label)
    bars.sticky_edges.y.append(0.0)                  # the axis starts at 0, as under ax.bar
    ax.add_collection(bars)


def node_histograms(run: Run, name: str, path: Path) -> None:
    """Figures 18–23: active nodes per position (deg) at t = 0, 20, …, 100 s; one bar per
    grid position, as wide as the grid's spacing, stacked by level."""
    fig, axes = plt.subplots(2, 3, figsize=(11, 5.2), sharey=True, sharex=True)
    snap_t = np.array([sn["t_s"] for sn in run.snapshots])
    pos, level = np.round(run.node_position_deg, 9), run.node_level
    grid, spacing = grid_of(run)
    levels = int(level.max()) + 1
    for ax, t in zip(axes.ravel(), HISTOGRAM_TIMES_S, strict=True):
        if len(snap_t) and t <= snap_t[-1] + 1e-9:
            a = run.snapshots[int(np.argmin(np.abs(snap_t - t)))]["active"][MOTOR]
            bottom = np.zeros(len(grid))
            for j in range(levels):
                sel = a & (level == j) & np.isfinite(pos)
                counts = np.bincount(np.searchsorted(grid, pos[sel]), minlength=len(grid))
                if counts.any():
                    _bars(ax, grid, counts, bottom, spacing, LEVEL_COLOR[j % len(LEVEL_COLOR)],
                          f"level {j}")
                bottom += counts
            ax.set_title(f"t = {t} s: {int(a.sum())} nodes", fontsize=9)
        else:
            ax.set_title(f"t = {t} s: not reached", fontsize=9)
        ax.set_xlim(-spacing / 2, 360 - spacing / 2)
        ax.set_xticks(np.arange(0, 361, 90))
    for ax in axes[1]:
        ax.set_xlabel("node position (deg)")
    for ax in axes[:, 0]:
        ax.set_ylabel("active nodes")
    handles = {h.get_label(): h for ax in axes.ravel() for h in ax.collections}
    if handles:
        fig.legend(list(handles.values()), list(handles), fontsize=8, loc="upper right", ncol=levels)
    fig.suptitle(f"{name}, motor 1: node positions, {spacing:g}° bins (the network's grid)",
                 fontsize=10, x=0.02, ha="left")
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    _save(fig, path)


def input_parts(run: Run, name: str, path: Path) -> None:
    """Figure 16: the parts of u (u_sl solid where applied, m = 0; u_a dashed; u_k dotted)
    and u itself."""
    fig, ax = plt.subplots(figsize=(9, 3.5))
    s = run.series
    applied = 1.0 - s["m"][:, MOTOR]
    t = run.t_s
    ax.plot(*envelope(t, s["u_V"][:, MOTOR]), "-", lw=1.6, color="0.8", label="u")
    ax.plot(*envelope(t, applied * s["u_sl_V"][:, MOTOR]), "-", lw=0.8, color=COLOR["u_sl"],
            label="u_sl where applied (m = 0)")
    ax.plot(*envelope(t, s["u_a_V"][:, MOTOR]), "--", lw=0.6, color=COLOR["u_a"], label="u_a")
    ax.plot(*envelope(t, s["u_k_V"][:, MOTOR]), ":", lw=0.6, color=COLOR["u_k"], label="u_k")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("V")
    _legend(ax)
    ax.set_title(f"{name}, motor 1: parts of u; sliding guard on {100 * applied.mean():.1f} % "
                 "of the time", fontsize=9)
    fig.tight_layout()
    _save(fig, path)


def _nodes_at_end(name: str, run: Run, q_rad: np.ndarray):
    """Motor 1's active nodes at the last snapshot: their positions (deg) and levels, and on
    ``q_rad`` where none of them acts (|Ψ_i| below REACH of its peak); None for a network
    without positions (Fourier) or a controller the catalog does not hold."""
    if name not in CONTROLLERS or not run.snapshots or run.node_position_deg is None:
        return None
    basis = network_nodes(name, run.config)
    if basis is None or not np.isfinite(run.node_position_deg).all():
        return None
    active = np.asarray(run.snapshots[-1]["active"][MOTOR], bool)
    fine = np.abs(basis.angle_factor(np.linspace(0.0, 2.0 * np.pi, 2880, endpoint=False)))
    psi = np.abs(basis.angle_factor(q_rad))[:, active]
    acts = (psi >= REACH * fine.max(axis=0)[active]).any(axis=1)   # (q,), False without nodes
    return run.node_position_deg[active], run.node_level[active], ~acts


def learned_friction(runs: dict[str, Run], path: Path) -> None:
    """Not in the thesis: each method's learned f̂_p at the end of its run against the true
    f_p, one panel per method on the plausible range (−1× to 2× max |f_p|), or on the
    estimate's own range, said in the title, where it leaves it. Below the curves, ticks mark
    motor 1's active nodes (colour = level) and a shaded band the angles no active node
    reaches (|Ψ_i| under e^−2 of its peak, 2σ of a Gaussian): where the thesis's 6.5 says an
    RBF network "does not have any approximation capability"."""
    with_net = {n: r for n, r in runs.items() if r.final_estimates}
    fig, axes = plt.subplots(max(1, len(with_net)), 1, figsize=(9, 2.0 * max(1, len(with_net)) + 0.5),
                             sharex=True, squeeze=False)
    for ax, (name, run) in zip(axes[:, 0], with_net.items(), strict=False):
        est = run.final_estimates[MOTOR]
        deg = np.rad2deg(est["q_rad"])
        top = float(np.max(np.abs(est["f_true_V"])))
        ax.plot(deg, est["f_true_V"], "-", color="0.15", lw=2, label="$f_p$, true")
        ax.plot(deg, est["f_hat_V"], "-", color=COLOR["f_hat"], lw=1.2, label=r"$\hat{f}_p$, learned")
        lo, hi = float(est["f_hat_V"].min()), float(est["f_hat_V"].max())
        if lo < -top or hi > 2 * top:
            ax.set_title(f"{name}: $\\hat{{f}}_p$ spans {lo:.3g} … {hi:.3g} V, outside the plausible "
                         f"{-top:.2g} … {2 * top:.2g} V (own scale)", fontsize=9, color="C3")
        else:
            ax.set_ylim(-top, 2 * top)
            ax.set_title(f"{name}, motor 1, t = {run.duration:.0f} s", fontsize=9)
        nodes = _nodes_at_end(name, run, est["q_rad"])
        if nodes is not None:
            pos, level, bare = nodes
            y0, y1 = ax.get_ylim()
            rug = y0 + 0.08 * (y1 - y0)
            ax.fill_between(deg, y0, y1, where=bare, color="C3", alpha=0.12, lw=0,
                            label=f"no node acts ({100 * bare.mean():.0f} % of the turn)")
            ax.scatter(pos, np.full(len(pos), rug), marker="|", s=120,
                       c=[LEVEL_COLOR[j % len(LEVEL_COLOR)] for j in level],
                       label=f"active nodes ({len(pos)})")
            ax.set_ylim(y0, y1)
        ax.set_ylabel("V")
        _legend(ax)
    axes[-1, 0].set_xlabel("motor angle (deg)")
    axes[-1, 0].set_xlim(0, 360)
    axes[-1, 0].set_xticks(np.arange(0, 361, 45))
    fig.tight_layout()
    _save(fig, path)


def pi_summary(rows: list[dict], methods: list[str], thesis: dict, path: Path) -> None:
    """The comparison at a glance: PI index per method on a log axis, the thesis's value
    beside the simulated mean (both motors, every seed) with its spread over seeds (min–max
    of the per-seed means) as error bars."""
    fig, ax = plt.subplots(figsize=(8, 3.8))
    x = np.arange(len(methods))
    per_seed = [np.array([np.mean([r["pi_index"] for r in rows
                                   if r["method"] == m and r["seed"] == s])
                          for s in sorted({r["seed"] for r in rows if r["method"] == m})])
                for m in methods]
    sim = np.array([np.mean(v) if len(v) else np.nan for v in per_seed])   # nan: no run to show
    err = np.array([[sim[i] - v.min(), v.max() - sim[i]] if len(v) else [0.0, 0.0]
                    for i, v in enumerate(per_seed)]).T
    th = np.array([thesis.get(m, (np.nan, None))[0] or np.nan for m in methods], float)
    ax.bar(x - 0.2, th, 0.4, color="0.6", label="thesis (real robot)")
    seeds = max(len(v) for v in per_seed)
    ax.bar(x + 0.2, sim, 0.4, color=COLOR["e"], label=f"simulation, mean of {seeds} seed(s)",
           yerr=err if seeds > 1 else None, capsize=4)
    for i in range(len(methods)):
        for dx, v in ((-0.2, th[i]), (0.2, sim[i])):
            if np.isfinite(v):
                ax.text(x[i] + dx, v * 1.15, f"{v:.3g}", ha="center", fontsize=7)
    ax.set_yscale("log")
    shown = [v for v in (*th, *sim) if np.isfinite(v) and v > 0]
    if shown:   # room for the labels at 1.15×: a narrow range left them above the axes
        ax.set_ylim(min(shown) / 2.0, max(shown) * 2.0)
    ax.set_xticks(x, methods, fontsize=8)
    ax.set_ylabel("PI index (mean e², counts²)")
    ax.set_title("PI index (eq 52), lower is better", fontsize=9)
    _legend(ax)
    fig.tight_layout()
    _save(fig, path)


def method_figures(run: Run, name: str, folder: Path) -> list[Path]:
    """The figures of one method's run: the parts of u, and where its network has nodes,
    their positions and histograms."""
    folder.mkdir(parents=True, exist_ok=True)
    stem = folder_name(name)                     # a Python controller's spec holds / and :
    made = [folder / f"u_parts_{stem}.png"]
    input_parts(run, name, made[0])
    if run.node_position_deg is not None and np.isfinite(run.node_position_deg).any():
        made += [folder / f"node_positions_{stem}.png", folder / f"node_histograms_{stem}.png"]
        node_positions(run, name, made[1])
        node_histograms(run, name, made[2])
    return made


COMPARISON_FIGURES = ("tracking_error.png", "node_count.png", "learned_friction.png")
PI_SUMMARY = "pi_index_summary.png"      # pi_summary's, in a compare's figures/


def comparison_figures(runs: dict[str, Run], folder: Path, thesis: dict | None = None) -> list[Path]:
    """The figures that set the methods side by side: errors, node counts, learned f̂_p."""
    folder.mkdir(parents=True, exist_ok=True)
    made = [folder / name for name in COMPARISON_FIGURES]
    tracking_errors(runs, made[0], thesis)
    node_counts(runs, made[1], thesis)
    learned_friction(runs, made[2])
    return made

