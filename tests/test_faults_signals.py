"""Signals (issue 8: D23): SIGTERM cleans up like SIGINT; after SIGKILL the next run removes
the dead process's staging folder. In every case the output folder holds the old run's
files or the new run's, never a mixture."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from mecanum.cli import main

ROOT = Path(__file__).resolve().parents[1]

OLD = "duration_s = 0.2\ndt_s = 0.001\ntitle = 'old'\n"
#: long enough that the write phase (CSV of 5,001 rows, three PNGs) takes a while
NEW = "duration_s = 5.0\ndt_s = 0.001\ntitle = 'new'\n"


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT / "src") + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _staging(folder: Path) -> list[Path]:
    return [p for p in folder.iterdir() if "mecanum-stage" in p.name or "mecanum-old" in p.name]


def _state(out: Path) -> str:
    """'old' or 'new' if ``out`` holds exactly one run's complete files, else fail."""
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(
        [
            ".mecanum-output.json",
            "path.png",
            "speeds.png",
            "summary.json",
            "trajectory.csv",
            "wheels.png",
        ]
    ), names
    title = json.loads((out / "summary.json").read_text())["title"]
    rows = sum(1 for _ in (out / "trajectory.csv").open()) - 1
    assert (title, rows) in (("old", 201), ("new", 5001)), (title, rows)
    return title


def _signal_during_write(tmp_path: Path, sig: int) -> tuple[subprocess.Popen, bool]:
    """Start the long run over an existing output and send ``sig`` once its staging folder
    exists (during the write phase). Returns the process and whether the signal was sent
    while staging was under way."""
    old, new = tmp_path / "old.toml", tmp_path / "new.toml"
    old.write_text(OLD)
    new.write_text(NEW)
    out = tmp_path / "out"
    assert main(["simulate", str(old), "--out", str(out), "--plots"]) == 0  # in-process: faster
    proc = subprocess.Popen(
        [sys.executable, "-m", "mecanum", "simulate", str(new), "--out", str(out), "--plots"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env=_env(),
    )
    hit = False
    deadline = time.monotonic() + 120
    while proc.poll() is None and time.monotonic() < deadline:
        if _staging(tmp_path):
            time.sleep(0.05)  # inside the write phase
            proc.send_signal(sig)
            hit = True
            break
        time.sleep(0.002)
    proc.wait(timeout=120)
    return proc, hit


def test_sigterm_during_write_cleans_up(tmp_path):
    sig = signal.SIGTERM
    proc, hit = _signal_during_write(tmp_path, sig)
    err = proc.stderr.read().decode() if proc.stderr else ""
    assert "Traceback" not in err, err
    assert hit, "the run ended before its staging folder was seen"
    assert proc.returncode in (128 + sig, 0), err  # 0: the signal came after the commit
    assert _staging(tmp_path) == []
    state = _state(tmp_path / "out")
    if proc.returncode == 128 + sig:
        assert state in ("old", "new")  # a signal during the commit is deferred to its end


def test_sigkill_then_rerun_removes_the_staging_folder(tmp_path):
    proc, hit = _signal_during_write(tmp_path, signal.SIGKILL)
    out = tmp_path / "out"
    if hit and proc.returncode == -signal.SIGKILL:
        assert _state(out) in ("old", "new")  # SIGKILL mid-write: the old folder is intact
    assert main(["simulate", str(tmp_path / "old.toml"), "--out", str(out), "--plots"]) == 0
    assert _staging(tmp_path) == []
    assert _state(out) == "old"


def test_sigterm_during_computation_leaves_nothing(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "mecanum",
            "study",
            "sweep",
            "--out",
            str(out),
            "--samples",
            "400",
            "--chunk-size",
            "1",
            "--duration",
            "20",
            "-q",
        ],  # fmt: skip
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env=_env(),
    )
    deadline = time.monotonic() + 120
    while proc.poll() is None and time.monotonic() < deadline:
        if len(list((out / "chunks").glob("chunk_*.npz"))) >= 1:
            proc.send_signal(signal.SIGTERM)
            break
        time.sleep(0.005)
    proc.wait(timeout=120)
    err = proc.stderr.read().decode() if proc.stderr else ""
    assert proc.returncode in (143, 0), err
    assert "Traceback" not in err
    # chunks are atomic: no temporary file is left; the sweep resumes from what it wrote
    assert not [p for p in (out / "chunks").iterdir() if p.suffix == ".tmp"]
