"""`hsv screenshot RUN_DIR`: render the run's rerun dashboard headless, on the CPU, into a PNG.

Needs a Vulkan driver for the bundled viewer: on Debian `apt-get install -y mesa-vulkan-drivers`
(lavapipe, no GPU and no display needed).
"""
from __future__ import annotations

import sys
from pathlib import Path

from fcs.runtime.process.lifecycle import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK

HELP = "Render the dashboard of RUN_DIR/run.rrd (or an .rrd file) into a PNG, headless (mesa-vulkan-drivers)."


def add_arguments(p) -> None:
    p.add_argument("run", help="run folder (with run.rrd) or an .rrd file")
    p.add_argument("--out", help="PNG to write (default: RUN_DIR/dashboard.png)")
    p.add_argument("--timeout", type=float, default=120.0, help="give up after this many seconds (default 120)")


def main(args) -> int:
    src = Path(args.run)
    rrd = src / "run.rrd" if src.is_dir() else src
    if not rrd.is_file():
        print(f"hsv: error: no recording at {rrd} (run with telemetry on: hsv run --mode lockstep ...)",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    png = Path(args.out) if args.out else rrd.with_name("dashboard.png")
    if png.is_dir() or png.is_symlink():
        print(f"hsv screenshot: error: --out {png} is a {'folder' if png.is_dir() else 'symbolic link'}: "
              f"give the path of the PNG to write", file=sys.stderr)
        return EXIT_BAD_INPUT
    if not png.parent.is_dir():
        print(f"hsv screenshot: error: --out {png}: no folder {png.parent}", file=sys.stderr)
        return EXIT_BAD_INPUT
    from sim_bridge.tools.telemetry.screenshot import ScreenshotUnavailable, render_screenshot  # rerun: only here
    try:
        render_screenshot(rrd, png, timeout_s=args.timeout)
    except ScreenshotUnavailable as exc:
        print(f"hsv: cannot render here: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except (TimeoutError, FileNotFoundError) as exc:
        print(f"hsv: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    print(f"wrote {png}")
    return 0
