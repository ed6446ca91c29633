"""Benchmark: `mecanum reproduce` end to end, cold (empty JIT cache) and warm.

Targets: the full run, JIT compilation included, under 60 s on 2 cores (issue 5); the
``--quick`` run at most a third of the full run's wall time, cold and warm (issue 14). Cold
runs use an empty ``NUMBA_CACHE_DIR`` so that every compiled function is built from scratch;
warm runs reuse that cache. Both settings are measured in the same session, each the
other's baseline; the CPU time of the child process is printed beside the wall time (on a
shared machine wall time also counts the waiting).
Each run's per-step wall times (its reproduce.json) are printed too, and the ratios
without the optional MuJoCo section (present only where the ``mujoco`` extra is installed).
A third cold ``--quick`` run with ``MECANUM_BACKGROUND_COMPILE=0`` is the baseline of the
background compilation (studies/precompile.py: a second process compiles the dynamics
kernel while the quick run compiles the controller's, then half of the derived outputs
while the run compiles the other half; the tracking kernels while the full run compiles
the dynamics); it pays off only where a second core is free.
Merges ``{"reproduce": {...}}`` into ``bench/results.json``.
Run: ``python bench/bench_reproduce.py`` (about 3 minutes).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import merge_results  # noqa: E402

STEPS: dict[str, dict[str, float]] = {}


def run(args: list[str], cache: str, name: str, **env_extra: str) -> tuple[float, float]:
    """Wall time and CPU time (user + system of the child and its children) [s] of one
    reproduce run; its per-step wall times (from reproduce.json) go into STEPS[name]."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, **env_extra)
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "out")
        before = os.times()
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "mecanum", "reproduce", "--out", out, *args],
            check=True,
            env=env,
            capture_output=True,
        )
        wall = time.perf_counter() - t0
        after = os.times()
        STEPS[name] = json.loads((Path(out) / "reproduce.json").read_text())["timings_s"]
        cpu = (after.children_user - before.children_user) + (
            after.children_system - before.children_system
        )
        return wall, cpu


def main() -> None:
    with tempfile.TemporaryDirectory() as cache:
        cold_full = run([], cache, "full cold")
        warm_full = run([], cache, "full warm")
    with tempfile.TemporaryDirectory() as cache:
        cold_quick = run(["--quick"], cache, "quick cold")
        warm_quick = run(["--quick"], cache, "quick warm")
    with tempfile.TemporaryDirectory() as cache:
        cold_serial = run(["--quick"], cache, "quick 1-proc", MECANUM_BACKGROUND_COMPILE="0")
    ratio_cold = cold_quick[0] / cold_full[0]
    ratio_warm = warm_quick[0] / warm_full[0]
    res = {
        "full_cold_s": cold_full[0],
        "full_warm_s": warm_full[0],
        "quick_cold_s": cold_quick[0],
        "quick_warm_s": warm_quick[0],
        "full_cold_cpu_s": cold_full[1],
        "full_warm_cpu_s": warm_full[1],
        "quick_cold_cpu_s": cold_quick[1],
        "quick_warm_cpu_s": warm_quick[1],
        "quick_over_full_cold": ratio_cold,
        "quick_over_full_warm": ratio_warm,
        "quick_cold_no_background_compile_s": cold_serial[0],
        "quick_cold_no_background_compile_cpu_s": cold_serial[1],
        "target_full_cold_s": 60.0,
        "target_quick_over_full": 1.0 / 3.0,
        "meets_target": cold_full[0] < 60.0,
        "quick_meets_target": max(ratio_cold, ratio_warm) <= 1.0 / 3.0,
        "cpus": os.cpu_count(),
    }
    head = f"{'mecanum reproduce':<20}{'cold wall [s]':>14}{'cold CPU [s]':>14}"
    print(head + f"{'warm wall [s]':>15}{'warm CPU [s]':>14}")
    for name, c, w in (("full", cold_full, warm_full), ("--quick", cold_quick, warm_quick)):
        print(f"{name:<20}{c[0]:>14.1f}{c[1]:>14.1f}{w[0]:>15.1f}{w[1]:>14.1f}")
    print(f"{'--quick, 1 process':<20}{cold_serial[0]:>14.1f}{cold_serial[1]:>14.1f}")
    print(f"quick / full (wall): cold {ratio_cold:.2f}, warm {ratio_warm:.2f} (target <= 0.33)")
    print(f"target: full cold < 60 s -> {'met' if res['meets_target'] else 'NOT met'}")
    # where the time goes: each step's wall time [s] in each run (reproduce.json)
    steps = list(dict.fromkeys(k for t in STEPS.values() for k in t))
    print(f"{'step':<44}" + "".join(f"{n:>12}" for n in STEPS))
    for k in steps:
        print(f"{k[:43]:<44}" + "".join(f"{STEPS[n].get(k, 0.0):>12.1f}" for n in STEPS))
    res["steps_s"] = STEPS
    mj = STEPS.get("full warm", {}).get("MuJoCo validation", 0.0)
    if mj:  # the ratio the --quick target means without the optional MuJoCo section
        res["quick_over_full_warm_without_mujoco"] = warm_quick[0] / (warm_full[0] - mj)
        res["quick_over_full_cold_without_mujoco"] = cold_quick[0] / (
            cold_full[0] - STEPS["full cold"].get("MuJoCo validation", 0.0)
        )
        print(
            "quick / full without the MuJoCo section (wall): cold "
            f"{res['quick_over_full_cold_without_mujoco']:.2f}, warm "
            f"{res['quick_over_full_warm_without_mujoco']:.2f}"
        )
    merge_results("reproduce", res)


if __name__ == "__main__":
    main()
