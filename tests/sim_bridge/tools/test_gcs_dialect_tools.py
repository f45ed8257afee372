"""Stock pymavlink tools on a run's tlog after the one documented step, `hsv dialect install`.

Honest before/after: the tools run against a pristine copy of this environment's pymavlink (without
any hsv files, put first on PYTHONPATH), so the test sees them fail before the step and work after
it, without depending on what an earlier run installed. The same command is then run in the real
environment (the README's step), twice: idempotent.
"""
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from hsv_harness import hsv, load

ROOT = Path(__file__).resolve().parents[3]
BIN = Path(sys.executable).parent
pytestmark = [pytest.mark.slow, pytest.mark.process]
VERIFY = ROOT / "docs" / "verify_tlog_signatures.py"  # the README's recipe, as a script


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("tlog") / "run"
    hsv("run", "--scenario", "fig2", "--mode", "lockstep", "--duration", "2", "--no-plots", "--telemetry", "off",
        "--out", str(out))
    return out


@pytest.fixture
def pristine(tmp_path):
    """(env, site) of a user with a fresh home whose pymavlink is a copy without the hsv dialect."""
    import pymavlink
    site = tmp_path / "site"
    shutil.copytree(Path(pymavlink.__file__).resolve().parent, site / "pymavlink", symlinks=False,
                    ignore=shutil.ignore_patterns("__pycache__", "hsv.*"))
    home = tmp_path / "home"
    home.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "MAVLINK20"}
    env.update(HOME=str(home), PYTHONPATH=f"{site}{os.pathsep}{ROOT}", MPLBACKEND="Agg")
    return env, site


def tool(env, name, *args, cwd=None):
    return subprocess.run([sys.executable, str(BIN / name), *args], env=env, cwd=cwd, capture_output=True,
                          text=True, timeout=300)


def test_stock_tools_read_the_tlog_after_hsv_dialect_install(run_dir, pristine, tmp_path):
    env, site = pristine
    tlog = str(run_dir / "traffic.tlog")
    before = tool(env, "mavlogdump.py", "--dialect=hsv", "--types", "HSV_SENSOR", tlog)
    assert before.returncode != 0 and "hsv.xml" in before.stderr  # the user's problem of issue 13

    install = [sys.executable, "-m", "sim_bridge.tools.cli.main", "dialect", "install"]
    first = subprocess.run(install, env=env, capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    assert str(site) in first.stdout and first.stdout.count("generated") == 2 and "wrote mode names" in first.stdout
    again = subprocess.run(install, env=env, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and again.stdout.count("already current") == 4
    assert "mode names already present" in again.stdout
    check = subprocess.run([sys.executable, "-m", "sim_bridge.tools.cli.main", "dialect", "check"], env=env,
                           capture_output=True, text=True, timeout=120)
    assert check.returncode == 0, check.stdout

    dump = tool(env, "mavlogdump.py", "--dialect=hsv", "--types", "HSV_SENSOR", tlog)
    assert dump.returncode == 0, dump.stderr
    steps = [int(s) for s in re.findall(r"HSV_SENSOR \{.*?step : (\d+)", dump.stdout)]
    _, hist = load(run_dir)
    n = len(hist["t_s"])
    assert n == 2000
    assert set(steps) == set(range(n + 1))  # every sensor step of the run, and the end-of-run sample n

    loss = tool(env, "mavloss.py", "--dialect=hsv", tlog)  # without MAVLINK20: the v10 module is there too
    assert loss.returncode == 0, loss.stderr
    assert re.search(r"Total: \d+ packets, \d+ lost", loss.stdout)
    # mavgraph.py of pymavlink 2.4.50 reads the dialect too, but then calls Axes.plot_date, which
    # matplotlib >= 3.9 no longer has (a stock-tool bug, in the README); it is not run here

    # the README's recipes: mavlink_connection(path, dialect="hsv"), and the signatures with link.key
    verify = subprocess.run([sys.executable, str(VERIFY), str(run_dir)], env=env, capture_output=True,
                            text=True, timeout=300)
    assert verify.returncode == 0, verify.stderr
    good, refused = map(int, re.match(r"(\d+) frames with a valid signature, (\d+) refused", verify.stdout).groups())
    assert good > 2 * n and refused == 0
    tampered = tmp_path / "tampered"
    tampered.mkdir()
    shutil.copy2(run_dir / "link.key", tampered / "link.key")
    data = bytearray((run_dir / "traffic.tlog").read_bytes())
    data[-3] ^= 0x55  # inside the last frame's signature
    (tampered / "traffic.tlog").write_bytes(bytes(data))
    verify = subprocess.run([sys.executable, str(VERIFY), str(tampered)], env=env, capture_output=True,
                            text=True, timeout=300)
    assert verify.stdout.startswith(f"{good - 1} frames with a valid signature, 1 refused"), verify.stdout

    gone = subprocess.run([sys.executable, "-m", "sim_bridge.tools.cli.main", "dialect", "uninstall"], env=env,
                          capture_output=True, text=True, timeout=120)
    assert gone.returncode == 0 and gone.stdout.count("removed") == 5
    assert not list((site / "pymavlink" / "dialects").glob("v*/hsv.*"))


def test_the_documented_step_in_this_environment_is_idempotent(tmp_path):
    env = {**os.environ, "HOME": str(tmp_path)}
    for _ in range(2):
        r = subprocess.run([sys.executable, "-m", "sim_bridge.tools.cli.main", "dialect", "install"], env=env,
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
    assert r.stdout.count("already current") == 4
    r = subprocess.run([sys.executable, "-m", "sim_bridge.tools.cli.main", "dialect", "check"], env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0
    mm = tmp_path / ".pymavlink" / "custom_mode_map.json"
    mm.write_text('{"0": {"0": "SOMETHING_ELSE"}, "35": {"1": "X"}}')
    r = subprocess.run([sys.executable, "-m", "sim_bridge.tools.cli.main", "dialect", "install"], env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 1 and "--force" in r.stderr  # another table for MAV_TYPE_GENERIC is not replaced
    assert '"35"' in mm.read_text() and "SOMETHING_ELSE" in mm.read_text()
