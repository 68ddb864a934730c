"""Screenshots of a recording in the real Rerun viewer, rendered headless.

    python -m tools.screenshots [RRD] [--out DIR] [--wait S] [--view CONTROLLER]

Opens RRD (default results/compare/compare.rrd) in the ``rerun`` viewer on a virtual X
display (Xvfb with the Composite extension; Mesa's Vulkan rasterizer, lavapipe — the GL
backend fails there, plain Xvfb gives a black window), clicks through the method tabs
at the end of the recording (its "follow" button) and saves one PNG per tab as
DIR/rerun_<method>.png (default docs/figures); with --view,
also ``python -m hdsim view`` in MuJoCo's viewer as DIR/mujoco_view.png. Installs what
is missing with apt-get (Xvfb, Mesa's Vulkan driver, ImageMagick, xdotool): run as root
on a Debian/Ubuntu machine. Not part of CI.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from PIL import Image

from hdsim.controllers.python_api import folder_name

PACKAGES = ("xvfb", "imagemagick", "xdotool", "mesa-vulkan-drivers",  # the Rerun viewer
            "libgl1-mesa-dri")                                        # MuJoCo's viewer (GL)
SIZE = (1920, 1080)
DISPLAY = ":99"
TAB_ROW = (44, 58)      # pixel rows of the viewer's tab strip at this window size
FOLLOW = (54, 1064)     # the time panel's "follow" button: the viewer opens a file playing from t = 0


def ensure_tools() -> None:
    missing = [pkg for pkg in PACKAGES
               if subprocess.run(["dpkg", "-s", pkg], capture_output=True).returncode != 0]
    if missing:
        env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
        subprocess.run(["apt-get", "update", "-qq"], check=True, env=env)
        subprocess.run(["apt-get", "install", "-y", "-qq", *missing], check=True, env=env)


def rerun_binary() -> str:
    here = Path(sys.executable).parent / "rerun"
    found = str(here) if here.exists() else shutil.which("rerun")
    if found is None:
        raise SystemExit("error: the rerun viewer is not installed (pip install rerun-sdk)")
    return found


def grab(path: Path, env: dict) -> None:
    subprocess.run(["import", "-window", "root", str(path)], check=True, env=env)


def tab_centres(png: Path, count: int) -> list[int]:
    """x of each tab's label in the tab strip: runs of bright pixels split by wide gaps."""
    row = np.asarray(Image.open(png).convert("L"))[TAB_ROW[0]:TAB_ROW[1]].max(axis=0)
    xs = np.flatnonzero(row > 90)
    xs = xs[xs < SIZE[0] // 2]
    groups = np.split(xs, np.flatnonzero(np.diff(xs) > 14) + 1) if len(xs) else []
    centres = [int(g.mean()) for g in groups if len(g)]
    if len(centres) < count:
        raise SystemExit(f"error: found {len(centres)} tabs in the viewer, expected {count}")
    return centres[:count]


def methods_of(rrd: Path) -> list[str]:
    """The method tabs in the viewer's order: the blueprint's Tabs container (container kind
    1), its children's names (the runs themselves are logged in the order they finish)."""
    from rerun.chunk import RrdReader

    reader = RrdReader(rrd)
    containers = {}
    for store in reader.blueprints():
        for chunk in reader.stream(store=store).to_chunks():
            batch = chunk.to_record_batch()
            cols = {f.name: batch.column(i).to_pylist()[-1] for i, f in enumerate(batch.schema)}
            containers[chunk.entity_path.lstrip("/")] = cols
    tabs = next(c for c in containers.values() if c.get("ContainerBlueprint:container_kind") == [1])
    return [containers[child]["ContainerBlueprint:display_name"][0]
            for child in tabs["ContainerBlueprint:contents"]]


def rerun_tabs(rrd: Path, out: Path, wait: float, env: dict) -> None:
    """One screenshot per method tab of the recording."""
    methods = methods_of(rrd)
    viewer = subprocess.Popen([rerun_binary(), "--port", "9897", "--window-size",
                               f"{SIZE[0]}x{SIZE[1]}", str(rrd)], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        time.sleep(wait)
        subprocess.run(["xdotool", "mousemove", *map(str, FOLLOW), "click", "1"], check=True, env=env)
        time.sleep(1.5)
        with tempfile.TemporaryDirectory() as tmp:
            first = Path(tmp) / "first.png"
            grab(first, env)
            centres = tab_centres(first, len(methods))
        y = str(sum(TAB_ROW) // 2)
        for method, x in zip(methods, centres, strict=True):
            for _ in range(2):            # without a window manager a click may only focus
                subprocess.run(["xdotool", "mousemove", str(x), y, "click", "1"], check=True, env=env)
                time.sleep(1.5)
            subprocess.run(["xdotool", "mousemove", str(SIZE[0] // 2), str(SIZE[1] - 3)], check=True,
                           env=env)
            time.sleep(wait / 2)                   # a tab's views load their data when first shown
            shot = out / f"rerun_{folder_name(method)}.png"
            grab(shot, env)
            print(f"wrote {shot}")
    finally:
        os.killpg(viewer.pid, signal.SIGTERM)
        viewer.wait()


def mujoco_view(controller: str, out: Path, env: dict) -> None:
    """``python -m hdsim view --controller NAME`` a few seconds after its loop started."""
    view = subprocess.Popen([sys.executable, "-m", "hdsim", "view", "--controller", controller],
                            env=env, stdout=subprocess.PIPE, text=True, start_new_session=True)
    try:
        if "running at real time" not in view.stdout.readline():
            raise SystemExit("error: hdsim view did not start")
        time.sleep(8)
        window = subprocess.run(["xdotool", "search", "--name", "MuJoCo"], capture_output=True,
                                text=True, env=env, check=True).stdout.split()[0]
        shot = out / "mujoco_view.png"
        subprocess.run(["import", "-window", window, str(shot)], check=True, env=env)
        print(f"wrote {shot}")
    finally:
        os.killpg(view.pid, signal.SIGTERM)
        view.wait()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tools.screenshots", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("rrd", nargs="?", type=Path, default=Path("results/compare/compare.rrd"))
    parser.add_argument("--out", type=Path, default=Path("docs/figures"))
    parser.add_argument("--wait", type=float, default=24.0,
                        help="seconds to let the viewer load the file (half that per tab)")
    parser.add_argument("--view", metavar="CONTROLLER",
                        help="also MuJoCo's viewer running CONTROLLER (DIR/mujoco_view.png)")
    args = parser.parse_args(argv)
    if not args.rrd.is_file():
        print(f"error: {args.rrd}: no such recording", file=sys.stderr)
        return 2
    ensure_tools()
    args.out.mkdir(parents=True, exist_ok=True)
    runtime = tempfile.mkdtemp(prefix="xdg-")
    env = dict(os.environ, DISPLAY=DISPLAY, XDG_RUNTIME_DIR=runtime, WGPU_BACKEND="vulkan")
    xvfb = subprocess.Popen(["Xvfb", DISPLAY, "-screen", "0", f"{SIZE[0]}x{SIZE[1]}x24",
                             "-extension", "Composite"], stderr=subprocess.DEVNULL)
    try:
        time.sleep(2)
        rerun_tabs(args.rrd, args.out, args.wait, env)
        if args.view:
            mujoco_view(args.view, args.out, env)
    finally:
        xvfb.terminate()
        xvfb.wait()
        shutil.rmtree(runtime, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
