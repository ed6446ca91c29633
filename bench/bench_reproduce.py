"""Benchmark: `mecanum reproduce` end to end, cold (empty JIT cache) and warm.

Target (issue 5): the full run, JIT compilation included, under 60 s on 2 cores. Cold runs
use an empty ``NUMBA_CACHE_DIR`` so that every compiled function is built from scratch;
warm runs reuse that cache. Baseline in the same run: the reduced (``--quick``) setting.
Merges ``{"reproduce": {...}}`` into ``bench/results.json``.
Run: ``python bench/bench_reproduce.py`` (about 2-3 minutes).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import merge_results  # noqa: E402


def run(args: list[str], cache: str) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "mecanum", "reproduce", "--out", out, *args],
            check=True,
            env=env,
            capture_output=True,
        )
        return time.perf_counter() - t0


def main() -> None:
    with tempfile.TemporaryDirectory() as cache:
        cold_full = run([], cache)
        warm_full = run([], cache)
    with tempfile.TemporaryDirectory() as cache:
        cold_quick = run(["--quick"], cache)
        warm_quick = run(["--quick"], cache)
    res = {
        "full_cold_s": cold_full,
        "full_warm_s": warm_full,
        "quick_cold_s": cold_quick,
        "quick_warm_s": warm_quick,
        "target_full_cold_s": 60.0,
        "meets_target": cold_full < 60.0,
        "cpus": os.cpu_count(),
    }
    print(f"{'mecanum reproduce':<28}{'cold (JIT) [s]':>16}{'warm [s]':>12}")
    print(f"{'full':<28}{cold_full:>16.1f}{warm_full:>12.1f}")
    print(f"{'--quick (baseline)':<28}{cold_quick:>16.1f}{warm_quick:>12.1f}")
    print(f"target: full cold < 60 s -> {'met' if res['meets_target'] else 'NOT met'}")
    merge_results("reproduce", res)


if __name__ == "__main__":
    main()
