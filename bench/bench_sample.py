"""Where a sample's time goes: the whole compiled loop against MuJoCo's own stepping.

    python bench/bench_sample.py [--methods a,b,…] [--samples 20000] [--repeats 5]

For each method, in one process, CPU time (``time.process_time``) per 1 ms sample, medians
of the repeats:

- ``loop``: the compiled loop over ``--samples`` samples of a run in one call of
  ``simulator.advance_parts`` (the networks' event buffers emptied as a run does), after a
  first second that loads the kernels and gets the arm moving;
- ``mujoco, moving``: from the state the loop left, MuJoCo's substeps of the same number of
  samples with the last period's inputs held (the arm sliding, the friction constraints of
  the rotors active), through the same C ``mj_step`` the loop calls;
- the same without the noslip passes, and without the friction constraint (frictionloss 0):
  where MuJoCo's extra cost in motion goes (each a different physics: for the profile only);
- ``bare``: MuJoCo stepping the model at rest from its reset state, as bench/bench_run.py's
  ``bare, at rest`` (bench_run's other denominator replays a whole run's MuJoCo inputs).

``loop − mujoco, moving`` is hdsim's own cost (sensing, controllers, input chain, friction
level, logging, checks); the solver's iterations (all islands) are sampled every 100 substeps.
"""

from __future__ import annotations

import argparse
import statistics
import time

import mujoco
import numpy as np

import hdsim.catalog  # noqa: F401
from hdsim.config import load_config
from hdsim.plant.mujoco_c import profiler_off
from hdsim.sim.simulator import advance_parts, build, log_arrays

METHODS = "fuzzy-wavelet,fuzzy-fourier,pi,fuzzy-rbf,sanner-wavelet"
WARM_S = 1.0     # s simulated before the timed samples


def _cpu_us(f, per: int) -> float:
    start = time.process_time()
    f()
    return 1e6 * (time.process_time() - start) / per


def _steps(m, d, n: int) -> tuple[float, float]:
    """CPU µs for n substeps in blocks of 100, and the solver's iterations in the last
    substep of each block, averaged."""
    iters, start = [], time.process_time()
    for _ in range(n // 100):
        mujoco.mj_step(m, d, nstep=100)
        iters.append(int(d.solver_niter[: max(1, d.nisland)].sum()))
    return 1e6 * (time.process_time() - start), float(np.mean(iters))


def measure(method: str, samples: int) -> dict:
    warm = int(round(WARM_S / 0.001))
    cfg = load_config(sim={"duration": (warm + samples) * 0.001})
    parts = build(cfg, method)
    sub = cfg.sim.n_substeps
    log = log_arrays(parts, warm + samples)
    out = {}
    advance_parts(parts, log, 0, warm)
    out["loop"] = _cpu_us(lambda: advance_parts(parts, log, warm, warm + samples), samples)
    with profiler_off():
        m, d = parts.plant.model, parts.plant.data
        state = mujoco.MjData(m)
        mujoco.mj_copyData(state, m, d)
        us, out["iterations"] = _steps(m, d, samples * sub)
        out["mujoco, moving"] = us / samples
        for name, change in (("no noslip", lambda: setattr(m.opt, "noslip_iterations", 0)),
                             ("no friction constraint", lambda: m.dof_frictionloss.fill(0.0))):
            mujoco.mj_copyData(d, m, state)
            saved = (m.opt.noslip_iterations, m.dof_frictionloss.copy())
            change()
            out[f"mujoco, moving, {name}"] = _steps(m, d, samples * sub)[0] / samples
            m.opt.noslip_iterations, m.dof_frictionloss[:] = saved
        parts.plant.reset(np.random.default_rng(0))
        m.dof_frictionloss.fill(0.0)                # as bench_run's bare stepping: at rest
        start = time.process_time()
        mujoco.mj_step(m, d, nstep=samples * sub)
        out["bare"] = 1e6 * (time.process_time() - start) / samples
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--methods", default=METHODS)
    parser.add_argument("--samples", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    cols = ["loop", "mujoco, moving", "mujoco, moving, no noslip",
            "mujoco, moving, no friction constraint", "bare"]
    print("| method | " + " | ".join(f"{c} (µs)" for c in cols)
          + " | loop / bare | loop / mujoco moving | solver iterations per substep |")
    print("|---|" + "---|" * (len(cols) + 3))
    for method in args.methods.split(","):
        runs = [measure(method, args.samples) for _ in range(args.repeats)]
        med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
        print(f"| {method} | " + " | ".join(f"{med[c]:.1f}" for c in cols)
              + f" | {med['loop'] / med['bare']:.2f}× | {med['loop'] / med['mujoco, moving']:.2f}× "
              f"| {med['iterations']:.1f} |")


if __name__ == "__main__":
    main()
