"""Identify the simulated robot the way the thesis identified its own (6.3.1-4).

    hdsim identify [--config FILE] [--out DIR]

On the default plant (or the config's): Appendix A's rated point and the no-load speed on
the test bench; per motor Ĵ_p from the frequency response from DAC volts to motor speed
(stepped sines below 3 Hz, the compare's mirrored motion, friction on) and ĉ_p by least
squares of eq (7) without a separate Coulomb term over the slow triangular motion in closed
loop, with the least squares of eq (7) with the periodic friction beside; the flexible mode;
the amplifier's response (figure 12). Writes DIR/identify.json, DIR/bode.png,
DIR/amplifier.png and DIR/friction_speed.png (default results/identify/).
"""

from __future__ import annotations

import json
from pathlib import Path

from hdsim.cli import Parser, check_duration_out, check_writable, main_guard, out_lock
from hdsim.config import load_config

WRITTEN = ("identify.json", "bode.png", "amplifier.png", "friction_speed.png")


def main(argv: list[str] | None = None) -> int:
    parser = Parser(prog="hdsim identify", description=__doc__)
    parser.add_argument("--config", type=Path, help="YAML file overriding the defaults")
    parser.add_argument("--out", type=Path, help="output folder (default results/identify)")

    def body() -> int:
        args = parser.parse_args(argv)
        args.duration = None
        check_duration_out(args)
        config = load_config(args.config)
        out = args.out or Path("results") / "identify"
        check_writable(out)

        from hdsim.sim.identify import identify
        from hdsim.sim.io import write_text
        from hdsim.viz.identification import amplifier_plot, bode_plot, friction_speed_plot

        with out_lock(out, "an identification", [out / name for name in WRITTEN]):
            result = identify(config)
            write_text(out / "identify.json", json.dumps(result, indent=2) + "\n")
            bode_plot(result, out / "bode.png")
            amplifier_plot(result, out / "amplifier.png")
            friction_speed_plot(config, config.adaptive.c_hat, out / "friction_speed.png")
        for m in result["motors"]:
            fr = m["time_domain_with_friction"]
            print(f"motor {m['motor']}: J_p {m['J_p']:.4e} V·s²/rad, c_p {m['c_p']:.4e} V·s/rad "
                  f"(eq 51: 2.45e-3, 75e-3); with the periodic friction: J_p {fr['J_p']:.4e}, "
                  f"c_p {fr['c_p']:.4e}, friction mean {fr['friction_mean_V']:.3f} V")
        rated, free = result["rated_point"], result["no_load_rpm"]
        print(f"rated point (12 V, {result['catalogue']['torque_Nm']:.3f} N·m): "
              f"{rated['speed_rpm'][0]:.1f} rpm, {rated['current_A'][0]:.3f} A "
              f"(catalogue 55 rpm, 0.50 A); no load {free[0]:.1f} rpm")
        mode = result["flexible_mode"]
        peak = mode["measured_resonance_Hz"]
        print(f"flexible mode: anti-resonance {mode['anti_resonance_Hz']:.1f} Hz, resonance "
              f"{mode['resonance_Hz']:.1f} Hz (measured {mode['measured_anti_resonance_Hz']:g} Hz / "
              f"{'no peak: overdamped' if peak is None else f'{peak:g} Hz'})")
        print(f"wrote {out}")
        return 0

    return main_guard(body)

