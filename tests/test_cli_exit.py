"""The command-line entry points end the process without the interpreter's teardown
(:func:`mecanum.cli.exit_now`): the exit code, the printed output and the exit handlers
must be exactly those of an ordinary exit, and a thread still running is waited for."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT / "src") + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _run(code: str, tmp_path: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env=_env(),
        cwd=tmp_path,
        timeout=300,
    )


PRELUDE = """
import atexit, sys
atexit.register(lambda: print("exit handler ran", flush=True))
from mecanum.cli import run
"""


def test_exit_code_output_and_exit_handlers(tmp_path):
    out = _run(PRELUDE + "sys.argv = ['mecanum', '--version']\nrun()\n", tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines()[0].startswith("mecanum ")
    assert out.stdout.splitlines()[-1] == "exit handler ran"


def test_user_error_keeps_code_2_and_its_line(tmp_path):
    code = PRELUDE + "sys.argv = ['mecanum', 'simulate', 'nowhere.toml', '--out', 'o']\nrun()\n"
    out = _run(code, tmp_path)
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and out.stderr.startswith("error:"), out.stderr
    assert "Traceback" not in out.stderr
    assert out.stdout.strip() == "exit handler ran"


def test_long_output_to_a_pipe_is_delivered_whole(tmp_path):
    # the help of every command, written to a pipe, arrives complete (flushed before exit)
    ref = _run("from mecanum.cli import main\nmain(['simulate', '--help'])\n", tmp_path)
    out = _run(PRELUDE + "sys.argv = ['mecanum', 'simulate', '--help']\nrun()\n", tmp_path)
    assert out.returncode == 0
    assert out.stdout == ref.stdout + "exit handler ran\n"


def test_a_running_thread_is_waited_for(tmp_path):
    code = PRELUDE + (
        "import threading, time, pathlib\n"
        "def late():\n"
        "    time.sleep(0.3)\n"
        "    pathlib.Path('late.txt').write_text('done')\n"
        "threading.Thread(target=late).start()\n"
        "sys.argv = ['mecanum', '--version']\n"
        "run()\n"
    )
    out = _run(code, tmp_path)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "late.txt").read_text() == "done"
    assert out.stdout.splitlines()[-1] == "exit handler ran"


def test_simulate_writes_complete_outputs(tmp_path):
    scenario = tmp_path / "s.toml"
    scenario.write_text("duration_s = 0.5\ndt_s = 0.001\n")
    proc = subprocess.run(
        [sys.executable, "-m", "mecanum", "simulate", str(scenario), "--out", "o"],
        capture_output=True,
        text=True,
        env=_env(),
        cwd=tmp_path,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    rows = (tmp_path / "o" / "trajectory.csv").read_text().splitlines()
    assert len(rows) == 1 + 501
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["duration_s"] == 0.5
