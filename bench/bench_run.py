"""CPU time, wall time, real-time factor and peak memory of one run per method, beside bare
MuJoCo stepping of the same model for the same number of physics steps, measured in one process.

    python bench/bench_run.py [--duration 120] [--methods a,b,…] [--repeats 3]
    python bench/bench_run.py --mj-step [--duration 30] [--methods fuzzy-wavelet] [--repeats 5]

Two denominators, each timed in the run's process right after the run (kernels loaded and
run once before it, so the run's CPU excludes numba's load):

- ``bare, at rest``: ``mujoco.mj_step(m, d, nstep)`` from the reset state with nothing
  applied. The arm stays at rest, the rotors' friction constraints are off (frictionloss 0):
  cheaper than the MuJoCo work of a run.
- ``bare, replayed``: the run's own MuJoCo work and nothing else. The inputs the run gave
  MuJoCo (per substep ``ctrl`` and ``qfrc_applied``; per period the actuator gains, dof
  damping, frictionloss, tendon spring lengths and body masses the plant writes) are
  recorded once per method (a child process whose loop steps through a recording
  ``mj_step``), then replayed from the reset state through the loop's own C ``mj_step``
  from a compiled loop that only copies them in. The replay ends in the run's final
  ``qpos`` and ``qvel`` bit for bit (``replay = run`` column), so it is the run's stepping.

Ratios are of the process's CPU time (``time.process_time``: less sensitive to other work
on a shared machine), each repeat a fresh process, medians of the repeats' ratios.

``--mj-step``: the compiled loop calling MuJoCo's C mj_step (plant/mujoco_c.py) against
the same loop stepping through the public mujoco.mj_step (HDSIM_MJ_STEP=python), warm runs
(the loop loaded and run once before the timed run), the two alternating in fresh processes;
medians of the repeats.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
from numba import njit

from hdsim.plant.mujoco_c import FALLBACK_ENV

METHODS = "fuzzy-wavelet,fuzzy-fourier,pi,fuzzy-rbf,sanner-wavelet"
PER_PERIOD = ("gain", "damping", "frictionloss", "lengthspring", "body_mass")  # the plant's writes
PER_SUBSTEP = ("ctrl", "qfrc_applied")


def _model_inputs(m: mujoco.MjModel, d: mujoco.MjData) -> dict[str, np.ndarray]:
    """Every array of MuJoCo's that hdsim's plant writes (plant/plant.py), as views."""
    return {"gain": m.actuator_gainprm[:, 0], "damping": m.dof_damping,
            "frictionloss": m.dof_frictionloss, "lengthspring": m.tendon_lengthspring,
            "body_mass": m.body_mass, "ctrl": d.ctrl, "qfrc_applied": d.qfrc_applied}


def record(method: str, duration: float, path: Path) -> None:
    """One run of ``method`` whose loop steps MuJoCo through a Python ``mj_step`` that copies
    the inputs of each substep first; saved to ``path`` (.npz) with the final qpos and qvel."""
    from hdsim.config import load_config
    from hdsim.kernel_cache import use_kernel_cache
    from hdsim.sim.loop import Status, compiled_advance
    from hdsim.sim.simulator import build, log_arrays, loop_inputs

    use_kernel_cache()
    cfg = load_config(sim={"duration": duration})
    parts = build(cfg, method)
    m, d = parts.plant.model, parts.plant.data
    sub, steps = cfg.sim.n_substeps, int(round(duration / cfg.sim.ctrl_dt))
    views = _model_inputs(m, d)
    rows = {k: np.empty((steps if k in PER_PERIOD else steps * sub, *v.shape)) for k, v in views.items()}
    calls = [0]

    @ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)
    def recording_step(model_ptr, data_ptr):
        n = calls[0]
        if n % sub == 0:
            for k in PER_PERIOD:
                rows[k][n // sub] = views[k]
        for k in PER_SUBSTEP:
            rows[k][n] = views[k]
        mujoco.mj_step(m, d)
        calls[0] = n + 1

    log = log_arrays(parts, steps)
    loop = loop_inputs(parts, log)._replace(mj_step=recording_step)
    advance = compiled_advance(loop)
    k, status = 0, Status.DRAIN
    while status == Status.DRAIN:                 # as simulator.advance_parts
        k, status, _ = advance(loop, k, steps)
        for c in parts.ctrls:
            if c.network is not None:
                c.network.drain()
    if status != Status.ENDED or calls[0] != steps * sub:
        raise SystemExit(f"{method}: the recorded run stopped at sample {k} ({status.name})")
    np.savez(path, **rows, qpos=d.qpos, qvel=d.qvel)


@njit
def _replay(mj_step, handles, sub, gain, damping, frictionloss, lengthspring, body_mass, ctrl,
            qfrc_applied, m_gain, m_damping, m_frictionloss, m_lengthspring, m_body_mass,
            d_ctrl, d_qfrc_applied):
    """The recorded inputs copied into MuJoCo's arrays, one C mj_step per substep."""
    for p in range(gain.shape[0]):
        m_gain[:] = gain[p]
        m_damping[:] = damping[p]
        m_frictionloss[:] = frictionloss[p]
        m_lengthspring[:] = lengthspring[p]
        m_body_mass[:] = body_mass[p]
        for i in range(p * sub, (p + 1) * sub):
            d_ctrl[:] = ctrl[i]
            d_qfrc_applied[:] = qfrc_applied[i]
            mj_step(handles[0], handles[1])


def one(method: str, duration: float, recorded: Path | None = None) -> dict:
    """The run's CPU and wall time, then in the same process bare stepping at rest and (with
    ``recorded``) the replay of the run's inputs."""
    from hdsim.config import load_config
    from hdsim.kernel_cache import use_kernel_cache
    from hdsim.plant import Plant
    from hdsim.plant.mujoco_c import MJ_STEP, profiler_off
    from hdsim.sim.simulator import simulate

    use_kernel_cache()
    cfg = load_config(sim={"duration": duration})
    simulate(load_config(sim={"duration": cfg.sim.ctrl_dt}), method)   # kernels loaded, run once
    start, cpu_start = time.perf_counter(), time.process_time()
    run = simulate(cfg, method)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    out = {"method": method, "wall_s": wall, "cpu_s": cpu, "peak_mb": peak_mb,
           "diverged": run.diverged}
    del run
    plant = Plant(cfg.plant, cfg.friction, cfg.sim)
    m, d = plant.model, plant.data
    steps = int(round(duration / cfg.sim.ctrl_dt)) * cfg.sim.n_substeps
    with profiler_off():                         # as the loop steps it
        plant.reset(np.random.default_rng(0))
        m.dof_frictionloss.fill(0.0)
        start, cpu_start = time.perf_counter(), time.process_time()
        mujoco.mj_step(m, d, nstep=steps)
        out["rest_s"], out["rest_cpu_s"] = time.perf_counter() - start, time.process_time() - cpu_start
        if recorded is None:
            return out
        with np.load(recorded) as saved:
            inputs = {k: saved[k] for k in (*PER_PERIOD, *PER_SUBSTEP)}
            final = saved["qpos"], saved["qvel"]
        views = _model_inputs(m, d)
        handles = np.array([m._address, d._address], np.int64)
        args = (MJ_STEP, handles, cfg.sim.n_substeps, *(inputs[k] for k in (*PER_PERIOD, *PER_SUBSTEP)),
                *(views[k] for k in (*PER_PERIOD, *PER_SUBSTEP)))
        _replay(*args[:3], *(a[:0] for a in args[3:10]), *args[10:])   # compiled, untimed
        plant.reset(np.random.default_rng(0))
        start, cpu_start = time.perf_counter(), time.process_time()
        _replay(*args)
        out["replay_s"], out["replay_cpu_s"] = time.perf_counter() - start, time.process_time() - cpu_start
    out["replay_matches"] = bool(np.array_equal(d.qpos, final[0]) and np.array_equal(d.qvel, final[1]))
    return out


def _child(*args: str, env: dict | None = None) -> dict:
    out = subprocess.run([sys.executable, __file__, *args], capture_output=True, text=True,
                         env=env)
    if out.returncode != 0:
        raise SystemExit(f"bench_run.py {' '.join(args)} failed:\n{out.stderr}")
    return json.loads(out.stdout.splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=120.0)
    parser.add_argument("--methods", default=METHODS)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--mj-step", action="store_true",
                        help="C mj_step against the public-API fallback, warm runs")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    parser.add_argument("--record", help=argparse.SUPPRESS)
    parser.add_argument("--recorded", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child and args.record:
        record(args.child, args.duration, Path(args.record))
        print("{}")
        return
    if args.child:
        print(json.dumps(one(args.child, args.duration, Path(args.recorded) if args.recorded else None)))
        return
    if args.mj_step:
        mj_step_gain(args.methods, args.duration, args.repeats)
        return
    print("| method | run CPU (s) | bare at rest CPU (s) | bare replayed CPU (s) | run / at rest | "
          "run / replayed | replayed / at rest | replay = run | run wall (s) | real-time factor | "
          "peak RSS (MB) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as folder:
        for method in args.methods.split(","):
            recorded = Path(folder) / f"{method}.npz"
            _child("--child", method, "--duration", str(args.duration), "--record", str(recorded))
            results = [_child("--child", method, "--duration", str(args.duration), "--recorded",
                              str(recorded)) for _ in range(args.repeats)]   # fresh processes
            med = {k: statistics.median(r[k] for r in results)
                   for k in ("cpu_s", "rest_cpu_s", "replay_cpu_s", "wall_s")}
            ratio = {name: statistics.median(r[a] / r[b] for r in results) for name, a, b in
                     (("rest", "cpu_s", "rest_cpu_s"), ("replay", "cpu_s", "replay_cpu_s"),
                      ("replay/rest", "replay_cpu_s", "rest_cpu_s"))}
            same = all(r["replay_matches"] for r in results)
            print(f"| {method} | {med['cpu_s']:.2f} | {med['rest_cpu_s']:.2f} | "
                  f"{med['replay_cpu_s']:.2f} | {ratio['rest']:.2f}× | {ratio['replay']:.2f}× | "
                  f"{ratio['replay/rest']:.2f}× | {'yes' if same else 'NO'} | {med['wall_s']:.2f} | "
                  f"{args.duration / med['wall_s']:.1f}× | {max(r['peak_mb'] for r in results):.0f} |",
                  flush=True)
            for r in results:
                print(f"{method}: run {r['cpu_s']:.3f} s CPU, at rest {r['rest_cpu_s']:.3f}, "
                      f"replayed {r['replay_cpu_s']:.3f}", file=sys.stderr)


def mj_step_gain(methods: str, duration: float, repeats: int) -> None:
    """Wall and CPU time of the run (CPU: the process's own, less sensitive to other work on
    the machine) on each path."""
    print("| method | C mj_step: wall, CPU (s) | mujoco.mj_step: wall, CPU (s) | CPU time saved |\n"
          "|---|---|---|---|")
    for method in methods.split(","):
        walls: dict[str, list[float]] = {"c": [], "python": []}
        cpus: dict[str, list[float]] = {"c": [], "python": []}
        for _ in range(repeats):
            for path in walls:                   # alternating: both see the same machine
                env = {k: v for k, v in os.environ.items() if k != FALLBACK_ENV}
                if path == "python":
                    env[FALLBACK_ENV] = "python"
                result = _child("--child", method, "--duration", str(duration), env=env)
                walls[path].append(result["wall_s"])
                cpus[path].append(result["cpu_s"])
        wc, wp = statistics.median(walls["c"]), statistics.median(walls["python"])
        cc, cp = statistics.median(cpus["c"]), statistics.median(cpus["python"])
        print(f"| {method} | {wc:.2f}, {cc:.2f} | {wp:.2f}, {cp:.2f} | {100 * (cp - cc) / cp:.0f} % |")
        for name, d in (("wall", walls), ("CPU", cpus)):
            print(f"each run's {name} (s): C {', '.join(f'{w:.2f}' for w in d['c'])}; "
                  f"mujoco.mj_step {', '.join(f'{w:.2f}' for w in d['python'])}", file=sys.stderr)


if __name__ == "__main__":
    main()
