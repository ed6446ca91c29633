"""Benchmark of `mecanum sweep`: cases per second of a 10,000-case sweep in-process and on
a local Dask cluster of 2 worker processes, beside one direct ``simulate_batch`` call of
the same cases (the baseline, measured in the same run): what chunking, Dask, the
per-case summaries and the files cost.

    python bench/bench_sweep.py [--cases 10000]

Each case: the paper's straight run (0.1 N m per wheel) for 2 s at 2 ms, every 10th step
kept (our choice: short runs, so that the overhead is visible), mass and roller angle
drawn by a Latin hypercube. Beside it, the ``mecanum study sweep`` preset (K and F0
drawn, the same run length and case count, with its closed-form columns) through the same
machinery. Prints the figures; writes nothing but a temporary folder.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np


def plan(n: int):
    from mecanum.sweeps import build_plan

    return build_plan(
        {
            "duration_s": 2.0,
            "dt_s": 0.002,
            "record_every": 10,
            "drive": {"torques_Nm": [0.1, 0.1, 0.1, 0.1]},
            "sweep": {
                "method": "lhs",
                "samples": n,
                "seed": 0,
                "vary": {
                    "vehicle.mass_kg": {"dist": "uniform", "low": 6.6, "high": 7.4},
                    "vehicle.roller_angle_deg": {"dist": "uniform", "low": 35.0, "high": 55.0},
                },
            },
        }
    )


def direct(p) -> tuple[float, float]:
    """One simulate_batch call of every case (kernel only), and with the summaries."""
    from mecanum.simulate import simulate_batch
    from mecanum.sweeps.compute import chunk_scenarios, open_loop_row

    scs = [sc for i in range(p.n_chunks) for sc in chunk_scenarios(p, i)[1]]
    veh = [sc.build_vehicle() for sc in scs]
    surf = scs[0].build_surface()
    t0 = time.perf_counter()
    b = simulate_batch(veh, surf, np.array([0.1] * 4), 2.0, 0.002, record_every=10)
    t_kernel = time.perf_counter() - t0
    for j in range(len(b)):
        open_loop_row(b.build(j))
    return t_kernel, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=10_000)
    n = ap.parse_args().cases
    from mecanum.sweeps import run_scenario_sweep

    p = plan(n)
    small = plan(64)
    with tempfile.TemporaryDirectory() as tmp:
        run_scenario_sweep(small, Path(tmp) / "warm", pilot=False)  # compile / cache load
        t_kernel, t_direct = direct(p)
        t0 = time.perf_counter()
        a = run_scenario_sweep(p, Path(tmp) / "in", pilot=False)
        t_in = time.perf_counter() - t0
        t0 = time.perf_counter()
        b = run_scenario_sweep(p, Path(tmp) / "w2", workers=2, pilot=False)
        t_w2 = time.perf_counter() - t0
        same = (Path(tmp) / "in/results.csv").read_bytes() == (
            Path(tmp) / "w2/results.csv"
        ).read_bytes()
        from mecanum.studies.sweep import SweepSpec, run_sweep

        study = SweepSpec(n_samples=n, K_std_s_per_m=0.002, F0_std=0.005,
                          chunk_size=p.chunk_size, duration_s=2.0, dt_s=0.002)  # fmt: skip
        t0 = time.perf_counter()
        run_sweep(study, Path(tmp) / "study")
        t_study = time.perf_counter() - t0
    print(f"sweep of {n} cases ({p.n_chunks} chunks of {p.chunk_size}, kernel batch "
          f"{p.kernel_batch}); 2 s runs at 2 ms")  # fmt: skip
    rows = [
        ("one simulate_batch call, kernel only", t_kernel),
        ("one simulate_batch call + summaries (baseline)", t_direct),
        ("mecanum sweep, in-process", t_in),
        ("mecanum sweep, 2 local worker processes", t_w2),
        ("mecanum study sweep (K/F0 preset), in-process", t_study),
    ]
    for name, t in rows:
        print(f"  {name:<48s} {t:8.2f} s  {n / t:9.0f} cases/s  {t / t_direct:5.2f}x baseline")
    run_in, run_w2 = a.summary["wall_time_s"]["run"], b.summary["wall_time_s"]["run"]
    print(f"  chunks only: in-process {run_in:.2f} s, 2 workers {run_w2:.2f} s (no set-up, files)")
    print(f"  results bitwise equal in-process vs 2 workers: {same}")


if __name__ == "__main__":
    main()
