"""Two (or three) Linux network namespaces joined by veth pairs: the workstation and the board of a
HIL bench on one machine, for the two-machine tests (docs/two-machines.md).

    workstation  (plant, proxy, viewer)   veth 10.200.0.1/30  <---->  10.200.0.2/30 veth   board  (fcs)
    workstation                           veth 10.200.1.1/30  <---->  10.200.1.2/30 veth   intruder (optional)

Each namespace has its loopback and its veth ends only: no default route, no other interface, IPv6
off (no router solicitations or multicast reports), so nothing can be sent to any address but the
ones given here (the kernel counts an attempt in Ip OutNoRoutes, which the tests read). The intruder
gets one host route, to the workstation's 10.200.0.1 (it attacks the plant's address).

Names are unique per test process (`hsv<pid>w`, `hsv<pid>b`, `hsv<pid>i`; interfaces `hv<pid>w` ...),
so test runs of other users of the machine never meet these. `close()` kills every process inside
the namespaces (the ones started here and any other `ip netns pids` finds there: only this run can
have put them there), then deletes the namespaces (their veths go with them); it runs from the
fixture's finally and from atexit, whatever happens.
"""
from __future__ import annotations

import atexit
import json
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

WORKSTATION_ADDR = "10.200.0.1"
BOARD_ADDR = "10.200.0.2"
INTRUDER_SIDE_ADDR = "10.200.1.1"      # the workstation's end of the intruder's veth
INTRUDER_ADDR = "10.200.1.2"
_IP = shutil.which("ip") or "/usr/sbin/ip"


class NetnsUnavailable(RuntimeError):
    """The OS denies network namespaces here (the message says why): the tests skip with it."""


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    r = subprocess.run([_IP, *args], capture_output=True, text=True, timeout=30)
    if check and r.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {r.stderr.strip()}")
    return r


def unavailable_reason() -> str | None:
    """Why namespaces cannot be made here (not root, no CAP_NET_ADMIN, no `ip`), or None."""
    if not os.path.exists(_IP):
        return "the `ip` command (iproute2) is not installed"
    if os.geteuid() != 0:
        return "network namespaces need root (CAP_NET_ADMIN); this test runs as uid %d" % os.geteuid()
    name = f"hsvprobe{os.getpid()}"
    r = _ip("netns", "add", name, check=False)
    if r.returncode != 0:
        return f"the OS denies network namespaces: ip netns add: {r.stderr.strip()}"
    _ip("netns", "del", name, check=False)
    return None


class Netns:
    """The workstation and board namespaces (and, on demand, the intruder's); see the module docstring."""

    def __init__(self) -> None:
        pid = os.getpid()
        self.ws, self.board, self.intruder = f"hsv{pid}w", f"hsv{pid}b", f"hsv{pid}i"
        self.ws_if, self.board_if = f"hv{pid}w", f"hv{pid}b"
        self.ws_if2, self.intruder_if = f"hv{pid}x", f"hv{pid}i"
        self._made: list[str] = []
        self._procs: list[subprocess.Popen] = []
        self._closed = False
        atexit.register(self.close)
        try:
            for ns in (self.ws, self.board):
                self._add(ns)
            _ip("link", "add", self.ws_if, "netns", self.ws, "type", "veth", "peer", "name", self.board_if,
                "netns", self.board)
            self._address(self.ws, self.ws_if, WORKSTATION_ADDR)
            self._address(self.board, self.board_if, BOARD_ADDR)
        except BaseException:
            self.close()
            raise

    def _add(self, ns: str) -> None:
        _ip("netns", "add", ns)
        self._made.append(ns)
        self.exec(ns, "sysctl", "-qw", "net.ipv6.conf.all.disable_ipv6=1")
        self.exec(ns, "sysctl", "-qw", "net.ipv6.conf.default.disable_ipv6=1")
        _ip("-n", ns, "link", "set", "lo", "up")

    def _address(self, ns: str, ifname: str, addr: str) -> None:
        _ip("-n", ns, "addr", "add", f"{addr}/30", "dev", ifname)
        _ip("-n", ns, "link", "set", ifname, "up")

    def add_intruder(self) -> None:
        """The third namespace, joined to the workstation only, with a route to 10.200.0.1 alone."""
        if self.intruder in self._made:
            return
        self._add(self.intruder)
        _ip("link", "add", self.ws_if2, "netns", self.ws, "type", "veth", "peer", "name", self.intruder_if,
            "netns", self.intruder)
        self._address(self.ws, self.ws_if2, INTRUDER_SIDE_ADDR)
        self._address(self.intruder, self.intruder_if, INTRUDER_ADDR)
        _ip("-n", self.intruder, "route", "add", f"{WORKSTATION_ADDR}/32", "via", INTRUDER_SIDE_ADDR)

    # -- processes ---------------------------------------------------------------------------------
    def exec(self, ns: str, *argv: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
        """Run argv inside ns to completion (captured output)."""
        return subprocess.run([_IP, "netns", "exec", ns, *argv], capture_output=True, text=True, timeout=timeout)

    def start(self, ns: str, argv: list[str], log: Path | None = None, env: dict | None = None,
              **popen) -> subprocess.Popen:
        """argv inside ns in the background (`ip netns exec` execs it: the pid is the process's);
        stdout and stderr to `log` (or captured). Killed by close() if it still runs."""
        e = {**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})}
        if log is not None:
            with open(log, "ab") as fh:
                p = subprocess.Popen([_IP, "netns", "exec", ns, *argv], stdout=fh, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, env=e, **popen)
        else:
            p = subprocess.Popen([_IP, "netns", "exec", ns, *argv], stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True, env=e, **popen)
        self._procs.append(p)
        return p

    # -- what went over the wire -------------------------------------------------------------------
    def counters(self, ns: str) -> dict:
        """Interface packet counters and the kernel's IP/UDP counters of ns."""
        out = {}
        r = self.exec(ns, "ip", "-j", "-s", "link", "show")
        for link in json.loads(r.stdout or "[]"):
            st = link.get("stats64", {})
            out[link["ifname"]] = {"rx_packets": st.get("rx", {}).get("packets", 0),
                                   "tx_packets": st.get("tx", {}).get("packets", 0)}
        snmp = self.exec(ns, "cat", "/proc/net/snmp").stdout.splitlines()
        for i in range(0, len(snmp) - 1, 2):
            keys, vals = snmp[i].split(), snmp[i + 1].split()
            if keys and keys[0] in ("Ip:", "Udp:"):
                out.update({f"{keys[0][:-1]}.{k}": int(v) for k, v in zip(keys[1:], vals[1:])})
        return out

    def routes(self, ns: str) -> list[str]:
        return [line.strip() for line in self.exec(ns, "ip", "route", "show", "table", "all").stdout.splitlines()
                if line.strip() and not line.startswith(("local ", "broadcast "))]

    def interfaces(self, ns: str) -> list[str]:
        return [link["ifname"] for link in json.loads(self.exec(ns, "ip", "-j", "link", "show").stdout or "[]")]

    # -- the end -----------------------------------------------------------------------------------
    def close(self) -> None:
        """Kill what runs inside the namespaces, then delete them (idempotent; errors ignored)."""
        if self._closed:
            return
        self._closed = True
        for p in self._procs:
            if p.poll() is None:
                p.kill()
        for p in self._procs:
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                pass
        for ns in self._made:
            pids = _ip("netns", "pids", ns, check=False).stdout.split()
            for pid in pids:
                try:
                    os.kill(int(pid), signal.SIGKILL)
                except (OSError, ValueError):
                    pass
        if self._made:
            time.sleep(0.05)
        for ns in reversed(self._made):
            _ip("netns", "del", ns, check=False)
        self._made.clear()
