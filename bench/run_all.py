"""Run every benchmark in bench/ (each in its own process), then refresh the README table."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
SCRIPTS = [
    "bench_core.py",
    "bench_slip.py",
    "bench_drive.py",
    "bench_fuzzy.py",
    "bench_tracking.py",
    "bench_identify.py",
    "bench_study.py",
    "bench_reproduce.py",
    "bench_cli.py",
    "bench_scaling.py",
]

if __name__ == "__main__":
    for name in SCRIPTS:
        print(f"== {name}", flush=True)
        subprocess.run([sys.executable, str(HERE / name)], check=True)
    subprocess.run([sys.executable, str(HERE / "update_readme.py")], check=True)
