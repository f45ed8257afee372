"""Where a recording goes: .rrd file, a running viewer, a local gRPC server, a spawned viewer.

Everything here runs once at start-up, in the drain process (never on the hot path). What
rerun 0.41 does on its own, measured on this machine, and what this module does about it:

* `GrpcSink` to a URL nobody listens on makes `set_sinks` block ~5 s, then later `disconnect`
  block another ~5 s, and spams stderr on every flush. So `--connect` first probes the TCP port
  (0.25 s timeout); an unreachable viewer is reported once and the run goes on without it.
  A viewer that dies mid-run does not block rerun (checked): sends and flushes carry on.
* A `GrpcServerSink` on a port already in use fails only later, on flush. So `--serve` checks
  that the port can be bound first. The server buffers everything for late viewers up to
  `server_memory_limit` (rerun default "1GiB"; oldest data dropped first, static data kept).
* `rr.spawn` without a display hangs, so `--viewer` checks DISPLAY / WAYLAND_DISPLAY first and
  says clearly when there is none. If a viewer already listens on the port (e.g. the other
  process spawned it), it is reused instead of spawning a second one.
* The file sink (a separate tee sink) keeps every row even when a gRPC sink drops data.
"""
from __future__ import annotations

import argparse
import ipaddress
import os
import socket
import time
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import urlparse


DEFAULT_VIEWER_PORT = 9876          # rerun's default viewer port
PROBE_TIMEOUT_S = 0.25              # TCP probe of a --connect URL
VIEWER_START_TIMEOUT_S = 5.0        # wait for a spawned viewer to listen
_URL_SCHEMES = ("rerun", "rerun+http", "rerun+https")


class TelemetrySinkError(ValueError):
    """A sink request is malformed or the .rrd file cannot be created (start-up error)."""


@dataclass
class SinkConfig:
    """Which sinks a recorder opens. All off = telemetry disabled (push() is a cheap no-op).

    rrd_path: write the recording to this .rrd file (each process its own file).
    connect_url: stream to a running viewer, e.g. "rerun+http://127.0.0.1:9876/proxy".
    serve_port: host a gRPC server on serve_host:serve_port that viewers may attach to late
        (`rerun rerun+http://HOST:PORT/proxy`); None = no server.
    serve_host: its address (127.0.0.1 by default; another IPv4 address by explicit choice, e.g. the
        workstation's address on the bench network, so that a flight computer on a board streams to it).
    serve_memory_limit: how much the server buffers for late viewers, e.g. "1GiB" or "25%".
    viewer: spawn the bundled viewer (only if a display exists) and stream to it.
    viewer_port: port of the spawned (or already running) viewer.
    viewer_memory_limit: memory cap of a spawned viewer.
    """

    rrd_path: str | Path | None = None
    connect_url: str | None = None
    serve_port: int | None = None
    serve_host: str = "127.0.0.1"
    serve_memory_limit: str = "1GiB"
    viewer: bool = False
    viewer_port: int = DEFAULT_VIEWER_PORT
    viewer_memory_limit: str = "50%"

    def __post_init__(self) -> None:
        if self.connect_url is not None:
            parse_viewer_url(self.connect_url)
        for name in ("serve_port", "viewer_port"):
            port = getattr(self, name)
            if port is not None and not (isinstance(port, int) and 0 < port < 65536):
                raise TelemetrySinkError(f"{name} must be a port number 1..65535, got {port!r}")

    @property
    def enabled(self) -> bool:
        return bool(self.rrd_path or self.connect_url or self.serve_port or self.viewer)


@dataclass
class OpenedSinks:
    """What `open_sinks` attached, and the problems it met (each reported once)."""

    sinks: list = field(default_factory=list)
    names: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    serve_uri: str | None = None
    viewer_pid: int | None = None


def parse_viewer_url(url: str) -> tuple[str, int]:
    """(host, port) of a rerun gRPC URL; TelemetrySinkError if it is not one."""
    parsed = urlparse(url)
    if parsed.scheme not in _URL_SCHEMES or parsed.path != "/proxy" or not parsed.hostname:
        raise TelemetrySinkError(
            f"bad viewer URL {url!r}: expected rerun+http://HOST:PORT/proxy "
            f"(scheme one of {', '.join(_URL_SCHEMES)}, path /proxy)")
    try:
        port = parsed.port
    except ValueError as exc:
        raise TelemetrySinkError(f"bad viewer URL {url!r}: {exc}") from None
    if port is None:
        port = 443 if parsed.scheme == "rerun+https" else DEFAULT_VIEWER_PORT
    return parsed.hostname, port


def tcp_reachable(host: str, port: int, timeout_s: float = PROBE_TIMEOUT_S) -> str | None:
    """None if something accepts TCP connections at host:port, else the reason."""
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            return None
    except OSError as exc:
        return exc.strerror or type(exc).__name__


def port_bindable(port: int, host: str = "127.0.0.1") -> str | None:
    """None if host:port can be bound right now, else the reason."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        try:
            sock.bind((host, port))
            return None
        except OSError as exc:
            return exc.strerror or type(exc).__name__


def display_available(env: dict[str, str] | None = None) -> bool:
    """True if an X11 or Wayland display is advertised in the environment."""
    env = os.environ if env is None else env
    return bool(env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"))


def bundled_rerun_executable() -> str | None:
    """Path of the `rerun` binary shipped inside the rerun-sdk wheel, if present."""
    try:
        import rerun_cli  # heavy: only to find the bundled viewer
    except ImportError:
        return None
    path = Path(rerun_cli.__file__).with_name("rerun")
    return str(path) if path.is_file() and os.access(path, os.X_OK) else None


def _spawn_viewer(port: int, memory_limit: str) -> tuple[int | None, str | None]:
    """Start a detached viewer listening on port; (pid, None) or (None, problem)."""
    exe = bundled_rerun_executable()
    if exe is None:
        return None, "viewer not spawned: the bundled rerun binary was not found"
    # RERUN_APP_ONLY skips the viewer's analytics opt-in banner. Only ever set it for the
    # viewer binary: in a Python process it breaks `import rerun` (rerun-sdk 0.41).
    env = dict(os.environ, RERUN_APP_ONLY="true")
    import subprocess  # here, not at the top: off every process's start-up (a viewer is rare)
    try:
        proc = subprocess.Popen(
            [exe, "--bind", "127.0.0.1", "--port", str(port), "--memory-limit", memory_limit,
             "--expect-data-soon"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            env=env, start_new_session=True)
    except OSError as exc:
        return None, f"viewer not spawned: {exc}"
    deadline = time.monotonic() + VIEWER_START_TIMEOUT_S
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            return None, f"viewer exited at start-up with code {proc.returncode}"
        if tcp_reachable("127.0.0.1", port, 0.1) is None:
            return proc.pid, None
        time.sleep(0.1)
    return proc.pid, f"viewer did not listen on port {port} within {VIEWER_START_TIMEOUT_S:.0f} s"


def check_rrd_target(config: SinkConfig) -> Path | None:
    """The .rrd path of `config` (None if none); TelemetrySinkError if its folder is missing.

    The recorder calls it before starting the drain process, so the error comes at once.
    """
    if not config.rrd_path:
        return None
    path = Path(config.rrd_path)
    if not path.parent.is_dir():
        raise TelemetrySinkError(f"cannot write {path}: directory {path.parent} does not exist")
    return path


def open_sinks(config: SinkConfig) -> OpenedSinks:
    """Build the rerun sink objects for `config` (pass `.sinks` to RecordingStream.set_sinks).

    Raises TelemetrySinkError only for a .rrd file that cannot be created; every live-view
    problem is returned in `.problems` and that sink is skipped.
    """
    import rerun as rr   # here, not at import: a pushing process never needs rerun

    out = OpenedSinks()
    if config.rrd_path:
        path = check_rrd_target(config)
        try:
            out.sinks.append(rr.FileSink(str(path)))
        except Exception as exc:  # rerun raises its own error types
            raise TelemetrySinkError(f"cannot write {path}: {exc}") from exc
        out.names.append(f"file:{path}")
    if config.connect_url:
        host, port = parse_viewer_url(config.connect_url)
        reason = tcp_reachable(host, port)
        if reason is None:
            out.sinks.append(rr.GrpcSink(config.connect_url))
            out.names.append(f"connect:{config.connect_url}")
        else:
            out.problems.append(f"--connect {config.connect_url}: viewer not reachable ({reason});"
                                " live view disabled, the run and its .rrd continue")
    if config.serve_port:
        reason = port_bindable(config.serve_port, config.serve_host)
        if reason is None:
            server = rr.GrpcServerSink(config.serve_host, config.serve_port,
                                       server_memory_limit=config.serve_memory_limit)
            out.sinks.append(server)
            out.serve_uri = server.uri
            out.names.append(f"serve:{server.uri}")
        else:
            out.problems.append(f"--serve: cannot listen on {config.serve_host}:{config.serve_port} "
                                f"({reason}); no gRPC server for this run")
    if config.viewer:
        _add_viewer(config, out)
    return out


def _add_viewer(config: SinkConfig, out: OpenedSinks) -> None:
    import rerun as rr  # here, not at import: a pushing process never needs rerun

    url = f"rerun+http://127.0.0.1:{config.viewer_port}/proxy"
    if url == config.connect_url:
        return  # already streaming there
    if tcp_reachable("127.0.0.1", config.viewer_port) is None:
        out.sinks.append(rr.GrpcSink(url))  # a viewer already runs there: reuse it
        out.names.append(f"viewer:{url}")
        return
    if not display_available():
        out.problems.append(
            "--viewer: no display (DISPLAY and WAYLAND_DISPLAY are unset), viewer not spawned; "
            "use --serve and attach a viewer from a machine with a display, or open the .rrd")
        return
    pid, problem = _spawn_viewer(config.viewer_port, config.viewer_memory_limit)
    out.viewer_pid = pid
    if problem is not None and tcp_reachable("127.0.0.1", config.viewer_port) is not None:
        out.problems.append(f"--viewer: {problem}")
        return
    # (A spawn that lost the race for the port to the other process's viewer still connects.)
    out.sinks.append(rr.GrpcSink(url))
    out.names.append(f"viewer:{url}")


def add_sink_arguments(parser: argparse.ArgumentParser, *, default_rrd: str | None = None
                       ) -> None:
    """Add --rrd/--connect/--serve/--serve-memory-limit/--viewer/--no-telemetry to a CLI."""
    group = parser.add_argument_group("telemetry (rerun)")
    group.add_argument("--rrd", default=default_rrd, metavar="PATH",
                       help="write the recording to this .rrd file")
    group.add_argument("--connect", nargs="?", const=f"rerun+http://127.0.0.1:{DEFAULT_VIEWER_PORT}"
                       "/proxy", default=None, metavar="URL",
                       help="stream to a running viewer (default URL: %(const)s)")
    group.add_argument("--serve", nargs="?", type=int, const=DEFAULT_VIEWER_PORT + 1,
                       default=None, metavar="PORT",
                       help="host a gRPC server on 127.0.0.1 for late-attaching viewers "
                            "(default port %(const)s)")
    group.add_argument("--serve-memory-limit", default="1GiB", metavar="SIZE",
                       help="data the --serve server buffers for late viewers (default 1GiB)")
    group.add_argument("--viewer", action="store_true",
                       help="spawn the bundled viewer (needs a display)")
    group.add_argument("--no-telemetry", action="store_true", help="record nothing")


def sink_config_from_args(args: argparse.Namespace) -> SinkConfig:
    """SinkConfig from the arguments added by `add_sink_arguments`."""
    if args.no_telemetry:
        return SinkConfig()
    return SinkConfig(rrd_path=args.rrd, connect_url=args.connect, serve_port=args.serve,
                      serve_memory_limit=args.serve_memory_limit, viewer=args.viewer)


def parse_telemetry_spec(spec: str, *, default_rrd: str | Path | None = None) -> SinkConfig:
    """SinkConfig from a compact CLI spec, items joined by commas (combinable):

    off | rrd | rrd:PATH | connect | connect:URL | serve | serve:PORT | serve:ADDR:PORT | viewer
    e.g. "rrd,connect:rerun+http://127.0.0.1:9876/proxy", "rrd,serve:9877" or "rrd,serve:10.200.0.1:9877".
    "rrd" without a path uses `default_rrd` (e.g. the run folder's fcs.rrd).
    """
    cfg = SinkConfig()
    items = [item.strip() for item in str(spec).split(",") if item.strip()]
    if not items:
        raise TelemetrySinkError("empty telemetry spec (use 'off' to disable telemetry)")
    for item in items:
        kind, _, arg = item.partition(":")
        if kind == "off" and not arg:
            if len(items) > 1:
                raise TelemetrySinkError(f"'off' cannot be combined with other sinks: {spec!r}")
        elif kind == "rrd":
            cfg.rrd_path = arg or default_rrd
            if not cfg.rrd_path:
                raise TelemetrySinkError("'rrd' needs a path here: use rrd:PATH")
        elif kind == "connect":
            cfg.connect_url = arg or f"rerun+http://127.0.0.1:{DEFAULT_VIEWER_PORT}/proxy"
            parse_viewer_url(cfg.connect_url)
        elif kind == "serve":
            host, _, port = arg.rpartition(":")
            try:
                cfg.serve_port = int(port) if port else DEFAULT_VIEWER_PORT + 1
                cfg.serve_host = str(ipaddress.IPv4Address(host)) if host else "127.0.0.1"
            except ValueError:
                raise TelemetrySinkError(f"serve wants PORT or ADDR:PORT (an IPv4 address): {item!r}") from None
        elif kind == "viewer" and not arg:
            cfg.viewer = True
        else:
            raise TelemetrySinkError(f"unknown telemetry sink {item!r}; expected off, rrd[:PATH], "
                                     "connect[:URL], serve[:[ADDR:]PORT] or viewer")
    cfg.__post_init__()  # re-validate ports and URL
    return cfg
