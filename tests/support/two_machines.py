"""The two-machine bench of docs/two-machines.md, flown in network namespaces (tests/support/netns.py).

The docs' commands are read from the page itself (each block follows a `<!-- test: NAME -->` marker)
and run as written: the workstation's in the workstation namespace, from a project folder of its
own (`ws/`, with the project's .venv), the board's in the board namespace from `boardhome/hsv-hil`.
The only stand-ins are ssh and scp (there is no ssh server here): `ssh board 'CMD'` runs CMD in the
board's home folder and `scp -p SRC... DST` copies with `cp -p` (modes kept, as scp -p does), with
`board:PATH` meaning boardhome/PATH. Everything else is the real command line.
"""
from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs" / "two-machines.md"
BOARD = "board"


def docs_blocks(path: Path = DOCS) -> dict[str, list[str]]:
    """{marker name: the command lines of the code block after `<!-- test: NAME -->`} (comments dropped)."""
    text = path.read_text()
    out = {}
    for m in re.finditer(r"<!-- test: ([\w-]+) -->\s*```\w*\n(.*?)```", text, re.S):
        lines = [ln.split("  #", 1)[0].strip() for ln in m.group(2).splitlines()]
        out[m.group(1)] = [ln for ln in lines if ln and not ln.startswith("#")]
    return out


class Bench:
    """The workstation's and the board's project folders, and how to run commands on each."""

    def __init__(self, netns, tmp_path: Path) -> None:
        self.ns = netns
        self.ws = tmp_path / "ws"
        self.home = tmp_path / "boardhome"
        self.board = self.home / "hsv-hil"
        for d in (self.ws, self.board):
            d.mkdir(parents=True)
            (d / ".venv").symlink_to(ROOT / ".venv")
        self.logs = tmp_path

    def start_ws(self, line: str, log: str, env: dict | None = None) -> subprocess.Popen:
        return self.ns.start(self.ns.ws, shlex.split(line), log=self.logs / log, cwd=self.ws, env=env)

    def start_board(self, line: str, log: str, env: dict | None = None) -> subprocess.Popen:
        return self.ns.start(self.ns.board, shlex.split(line), log=self.logs / log, cwd=self.board, env=env)

    def run_ws(self, line: str, timeout: float = 300.0) -> subprocess.CompletedProcess:
        """A command of the workstation that needs no network (hsv collect), from its project folder."""
        r = subprocess.run(shlex.split(line), cwd=self.ws, capture_output=True, text=True, timeout=timeout)
        print(r.stdout[-3000:], r.stderr[-2000:], file=sys.stderr)
        return r

    def copy(self, line: str) -> None:
        """An `ssh board '...' && scp -p ...` line of the docs, with ssh and scp to the board's folders."""
        for part in line.split("&&"):
            argv = shlex.split(part)
            if argv[0] == "ssh":
                assert argv[1] == BOARD, line
                subprocess.run(argv[2], shell=True, cwd=self.home, check=True)
            elif argv[0] == "scp":
                files = [a for a in argv[1:] if not a.startswith("-")]
                paths = [self.home / f[len(BOARD) + 1:] if f.startswith(BOARD + ":") else self.ws / f for f in files]
                srcs = [str(q) for p in paths[:-1] for q in (sorted(p.parent.glob(p.name)) if "*" in p.name else [p])]
                subprocess.run(["cp", "-p", *srcs, str(paths[-1])], check=True)
            else:
                raise AssertionError(f"not an ssh or scp command: {part}")


def wait_for(path: Path, proc: subprocess.Popen, timeout_s: float = 60.0) -> None:
    """Until `path` exists (an event of the run), or `proc` ended (then its output is the error)."""
    deadline = time.monotonic() + timeout_s
    while not path.exists():
        if proc.poll() is not None:
            raise AssertionError(f"exited {proc.returncode} before {path.name} appeared")
        if time.monotonic() > deadline:
            raise AssertionError(f"{path} did not appear within {timeout_s} s")
        time.sleep(0.02)


def printed_lines(log: Path) -> list[str]:
    """The command lines `hsv run --remote-fcs` printed (indented under its instructions)."""
    return [ln.strip() for ln in log.read_text().splitlines() if ln.startswith("       ")]


def fly(bench: Bench, ws_line: str, run_rel: str, board_env: dict | None = None, ws_env: dict | None = None,
        tag: str = "run", timeout_s: float = 300.0, before_board=None) -> dict:
    """`hsv run --remote-fcs` (ws_line) on the workstation, the printed steps on the board, the files back
    and `hsv collect`. Returns what happened: the printed lines, the fcs command, exit codes, run folder.
    before_board(): called once the plant listens, before the board's flight computer starts."""
    run = bench.ws / run_rel
    hsv = bench.start_ws(ws_line, f"{tag}-hsv.log", env=ws_env)
    wait_for(run / "fcs_command.txt", hsv)
    if before_board is not None:
        before_board()
    copy_line, fcs_line, back_line = printed_lines(bench.logs / f"{tag}-hsv.log")
    bench.copy(copy_line)
    assert fcs_line == (run / "fcs_command.txt").read_text().strip()
    fcs = bench.start_board(fcs_line, f"{tag}-fcs.log", env=board_env)
    hsv_rc = hsv.wait(timeout_s)
    fcs_rc = fcs.wait(30)
    scp, collect = (p.strip() for p in back_line.split("&&"))
    bench.copy(scp)
    r = bench.run_ws(collect)
    assert r.returncode == 0, r.stderr
    return {"run": run, "copy": copy_line, "fcs": fcs_line, "back": back_line, "hsv_rc": hsv_rc, "fcs_rc": fcs_rc,
            "collect": r}


def load_json(path: Path) -> dict:
    return json.loads(path.read_text())


def env_without_display() -> dict:
    return {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
