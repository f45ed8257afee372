"""Dashboard screenshots (and other checks) with the bundled viewer in headless mode, on the CPU.

What works in rerun 0.41 on this machine (no GPU, no display):
  * `rerun --headless` runs the viewer without a window; `rerun.experimental.ViewerClient`
    spawns it (`ViewerClient.spawn(headless=True, executable_path=<bundled rerun>)`), opens
    files or gRPC URLs in it, moves the time cursor and saves screenshots.
  * It needs a Vulkan driver: the Debian package `mesa-vulkan-drivers` provides lavapipe (the
    llvmpipe CPU rasteriser). Without one the viewer panics ("No graphics adapter was found").
  * `rerun FILE --screenshot-to out.png --window-size WxH` also works, but needs an X server
    (e.g. `xvfb-run`), binds the default port 9876 and shoots before a large file has loaded.

`render_screenshot(rrd, png)` compacts the file (fewer chunks load faster), opens it headless,
waits for the load, puts the time cursor at the end of `sim_time` and saves the PNG once two
consecutive frames are identical. It raises `ScreenshotUnavailable` with the reason when the
machine cannot render.
"""
from __future__ import annotations

import contextlib
import glob
import os
import socket
import tempfile
import time
import warnings
from collections.abc import Iterator
from pathlib import Path

from fcs.runtime.telemetry.columns import SIM_TIMELINE
from fcs.runtime.telemetry.sink import bundled_rerun_executable
from sim_bridge.tools.telemetry.merge import merge_rrd

_ICD_DIRS = ("/usr/share/vulkan/icd.d", "/etc/vulkan/icd.d", "/usr/local/share/vulkan/icd.d")
_INSTALL_HINT = "apt-get install -y mesa-vulkan-drivers  (lavapipe: Vulkan on the CPU)"


class ScreenshotUnavailable(RuntimeError):
    """The headless viewer cannot run or render here; the message says why and what to do."""


def vulkan_drivers() -> list[str]:
    """Vulkan ICD manifests installed on this machine (empty: the viewer cannot render)."""
    env = os.environ.get("VK_ICD_FILENAMES") or os.environ.get("VK_DRIVER_FILES")
    found = [p for p in (env.split(os.pathsep) if env else []) if os.path.isfile(p)]
    for directory in _ICD_DIRS:
        found += sorted(glob.glob(os.path.join(directory, "*.json")))
    return found


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@contextlib.contextmanager
def headless_viewer(memory_limit: str = "2GiB") -> Iterator[object]:
    """A headless viewer on a free port: yields a `rerun.experimental.ViewerClient`; quits it."""
    exe = bundled_rerun_executable()
    if exe is None:
        raise ScreenshotUnavailable("the bundled rerun binary (rerun_cli/rerun) is missing")
    if not vulkan_drivers():
        raise ScreenshotUnavailable(f"no Vulkan driver installed; install one with: {_INSTALL_HINT}")
    from rerun.experimental import ViewerClient  # heavy (rerun): only for a screenshot

    try:
        client = ViewerClient.spawn(headless=True, port=_free_port(), executable_path=exe,
                                    hide_welcome_screen=True, memory_limit=memory_limit)
    except Exception as exc:
        raise ScreenshotUnavailable(f"headless viewer did not start ({exc}); "
                                    f"a Vulkan driver is needed: {_INSTALL_HINT}") from exc
    try:
        yield client
    finally:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                client.quit(timeout=5.0)
            except Exception:
                pass


def wait_for_recording(client, timeout_s: float, timeline: str = SIM_TIMELINE):
    """Poll until the viewer holds a recording with data on `timeline`; return that Timeline."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        state = client.get_state()
        if not state.loading:
            for recording in state.recordings:
                for tl in recording.timelines:
                    if tl.name == timeline and tl.end is not None:
                        return tl
        time.sleep(0.2)
    raise TimeoutError(f"no recording with a {timeline} timeline appeared within {timeout_s} s")


def render_screenshot(rrd_path: str | Path, png_path: str | Path, *, timeout_s: float = 90.0,
                      compact: bool = True) -> Path:
    """Render the dashboard of `rrd_path` into `png_path` (1920x1080); returns the PNG path.

    Raises FileNotFoundError for a missing .rrd, ScreenshotUnavailable if this machine cannot
    render, TimeoutError if the viewer does not finish in timeout_s.
    """
    rrd_path, png_path = Path(rrd_path).resolve(), Path(png_path).resolve()
    if not rrd_path.is_file():
        raise FileNotFoundError(f"no such .rrd file: {rrd_path}")
    if not png_path.parent.is_dir():
        raise FileNotFoundError(f"output directory does not exist: {png_path.parent}")
    deadline = time.monotonic() + timeout_s
    with tempfile.TemporaryDirectory() as tmp:
        source = rrd_path
        if compact:
            source = Path(tmp) / "compact.rrd"
            merge_rrd([rrd_path], source, compact=True)
        with headless_viewer() as client:
            client.open(str(source))
            timeline = wait_for_recording(client, max(1.0, deadline - time.monotonic()))
            client.set_time(SIM_TIMELINE, duration=timeline.end * 1e-9, play_state="paused")
            previous = None
            while True:  # chunks stream in lazily: wait for two identical frames
                time.sleep(1.0)
                frame = client.take_screenshot()
                if frame and frame == previous:
                    break
                previous = frame
                if time.monotonic() > deadline:
                    raise TimeoutError(f"viewer frames still changing after {timeout_s} s")
    png_path.write_bytes(frame)
    return png_path
