"""Benchmarks of the link and of telemetry, for `hsv bench` (figures, not tests).

- lockstep_x_realtime, lockstep_step_us: fig6 in lockstep over UDP (two real processes, telemetry
  off): speed as a multiple of real time, and the round trip of one step (plant sends sample k,
  command k arrives) measured by the plant; printed beside one in-process step and one bare
  loopback round trip between two processes, so the cost of the link itself is visible.
- telemetry_overhead_pct: the flight computer's real cycle (sensor datagram in, executive with the
  control task, command datagram out) with telemetry on and off in the same run, in interleaved
  blocks; the difference of the median cycle compute time.
"""
from __future__ import annotations

import json
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from fcs.app.main import build_node
from fcs.app.options import FcsOptions
from fcs.icd.codec import plant_codec
from fcs.icd.endpoint import UdpEndpoint
from fcs.law.mission import load_mission
from fcs.law.records import VALID_SMO, SensorSample
from fcs.runtime.executive.clock import monotonic_ns
from fcs.runtime.telemetry.sink import SinkConfig
from sim_bridge.plant.scenario import scenario_path

_ECHO = ("import socket,sys\ns=socket.socket(socket.AF_INET,socket.SOCK_DGRAM);s.bind(('127.0.0.1',0))\n"
         "print(s.getsockname()[1],flush=True)\nwhile True:\n d,a=s.recvfrom(2048)\n if d==b'q':break\n s.sendto(d,a)\n")


def loopback_rtt_us(n: int = 3000) -> dict:
    """Round trip of a 60-byte datagram to an echo process on 127.0.0.1 [us]."""
    p = subprocess.Popen([sys.executable, "-c", _ECHO], stdout=subprocess.PIPE, text=True)
    try:
        port = int(p.stdout.readline())
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.settimeout(1.0)
        msg = bytes(60)
        out = np.zeros(n, dtype=np.int64)
        for i in range(n):
            t0 = time.perf_counter_ns()
            s.sendto(msg, ("127.0.0.1", port))
            s.recvfrom(2048)
            out[i] = time.perf_counter_ns() - t0
        s.sendto(b"q", ("127.0.0.1", port))
        s.close()
    finally:
        p.wait(5)
    us = out[200:] / 1e3
    return {"p50": round(float(np.median(us)), 2), "p99": round(float(np.percentile(us, 99)), 2)}


def lockstep_bench(seconds: float = 20.0) -> dict:
    """fig6 over UDP in lockstep; the plant's summary gives speed and the per-step round trip."""
    with tempfile.TemporaryDirectory(prefix="hsv-bench-") as d:
        r = subprocess.run([sys.executable, "-m", "sim_bridge.tools.cli.main", "run", "--scenario", "fig6", "--mode",
                            "lockstep", "--duration", str(seconds), "--out", d, "--no-plots", "--telemetry", "off"],
                           capture_output=True, text=True, timeout=600)
        if r.returncode != 0:
            return {"error": r.stderr[-500:]}
        plant = json.loads((Path(d) / "plant_summary.json").read_text())
    lat = plant["latency_us"]
    return {"lockstep_x_realtime": plant["x_realtime"],
            "lockstep_step_us": {"p50": lat["p50"], "p99": lat["p99"]}}


def _trim_sample(step: int, valid: int) -> SensorSample:
    """A sensor sample at the nominal trim (what the bench feeds the flight computer)."""
    s = SensorSample()
    s.step, s.t_us, s.stamp_ns, s.valid = step, 1000 * step, 1, valid
    s.V_fps, s.h_ft, s.alpha_rad, s.theta_rad = 15060.0, 110000.0 + 0.01 * step, 0.031227, 0.031227
    return s


def telemetry_overhead(cycles_per_block: int = 2000, blocks: int = 6) -> dict:
    """Median cycle compute [us] of the fcs process's own node (UDP link, fig6, NN SMO) with telemetry
    off and on, interleaved in blocks in the same run."""
    key = bytes(range(32))
    n = cycles_per_block * blocks
    mission = load_mission(scenario_path("fig6"), duration_s=n * 0.001 + 1.0)
    enc, _ = plant_codec(key)
    with tempfile.TemporaryDirectory(prefix="hsv-bench-tlm-") as d:
        nodes, plants = {}, {}
        for name in ("off", "on"):
            plant = UdpEndpoint(0)
            opts = FcsOptions(scenario="bench", key_file="-", plant_port=plant.port, no_checkpoint=True,
                              no_blueprint=True)
            tlm = (SinkConfig(rrd_path=str(Path(d) / "bench.rrd")), "bench") if name == "on" else None
            node, link = build_node(mission, opts, key, lambda _m: None, tlm)
            plant.set_peer(link.ep.address)
            if node.tlm is not None:
                node.tlm.start()
            nodes[name], plants[name] = node, plant
        frames = [bytes(enc.encode_sensor(_trim_sample(k, VALID_SMO))) for k in range(n)]
        compute = {"off": [], "on": []}
        k = {"off": 0, "on": 0}
        for b in range(blocks * 2):
            name = ("off", "on")[b % 2]
            node, plant = nodes[name], plants[name]
            link = node.link
            for _ in range(cycles_per_block // 2):
                plant.send(frames[k[name]])
                k[name] += 1
                link.handle(link.ep.recv_wait(1.0))
                t0 = monotonic_ns()
                node.cycle(link.sample.step)
                compute[name].append(monotonic_ns() - t0)
                while plant.recv_nowait() >= 0:
                    pass
        summary = None
        for name, node in nodes.items():
            if node.tlm is not None:
                summary = node.tlm.close()
            node.link.close()
            plants[name].close()
    off = np.array(compute["off"][500:]) / 1e3
    on = np.array(compute["on"][500:]) / 1e3
    med_off, med_on = float(np.median(off)), float(np.median(on))
    return {"telemetry_overhead_pct": round(100.0 * (med_on - med_off) / med_off, 2),
            "cycle_compute_telemetry_off_us": {"p50": round(med_off, 2), "p99": round(float(np.percentile(off, 99)), 2)},
            "cycle_compute_telemetry_on_us": {"p50": round(med_on, 2), "p99": round(float(np.percentile(on, 99)), 2)},
            "telemetry_rows_sent": summary.get("rows_sent") if summary else None}
