"""One colour per quantity (RGB, 0-255), the same in the recording's tabs and the figures;
apart from both so that drawing a figure does not import rerun."""

COLOR = {
    "e": (235, 87, 70), "thesis": (170, 170, 170), "nodes": (80, 150, 240),
    "u": (235, 235, 235), "u_k": (255, 185, 60), "u_a": (90, 200, 120), "u_sl": (205, 100, 230),
    "m": (70, 200, 215), "f_true": (235, 235, 235), "f_hat": (255, 150, 30),
    "f_clipped": (255, 60, 60), "axis": (120, 120, 120), "link": (200, 200, 200),
    "tip_path": (80, 150, 240), "reference": (255, 150, 30), "slot": (75, 75, 75),
}
LEVEL_COLORS = [(90, 140, 255), (0, 205, 205), (90, 225, 100), (240, 225, 60), (255, 150, 40),
                (255, 80, 100), (225, 95, 225), (170, 170, 255), (210, 210, 210), (255, 200, 200)]
