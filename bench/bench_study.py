"""Benchmark of the roller-angle study and the sweep machinery.

Measures, in the same run:
* the paper's case (M_i = 0.1 N m, 25 s, dt = 1 ms) for 7 angles x 4 surfaces x 2 models as
  one call of the batch kernel, against the baseline of one ``simulate`` call per vehicle;
* a Monte Carlo sweep (256 draws of K, F0) in-process, on a LocalCluster of 2 threads and
  on a LocalCluster of 2 processes;
* the whole ``run_roller_angle_study`` and ``run_errata`` (tables + figures).

Prints the figures and merges them into bench/results.json under the key "study".
"""

from __future__ import annotations

import sys as _sys
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from _results import merge_results  # noqa: E402
from mecanum import SURFACE_PRESETS, paper_table_1, simulate, simulate_batch
from mecanum.studies.errata import run_errata
from mecanum.studies.roller_angle import run_roller_angle_study
from mecanum.studies.sweep import SweepSpec, run_sweep

ANGLES = (30.0, 35.0, 40.0, 45.0, 50.0, 55.0, 60.0)


def _best(fn, repeat: int = 3) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> dict:
    surfs = list(SURFACE_PRESETS.values())
    vehicles, surfaces, models = [], [], []
    for a in ANGLES:
        for s in surfs:
            for m in ("exact", "paper"):
                vehicles.append(paper_table_1(a))
                surfaces.append(s)
                models.append(m)
    torque = np.full(4, 0.1)
    n = len(vehicles)

    def batch():
        simulate_batch(
            vehicles, surfaces, torque, 25.0, 1e-3, model=models, record_every=25, postprocess=False
        )

    def loop():
        for v, s, m in zip(vehicles, surfaces, models):
            simulate(v, s, torque, 25.0, 1e-3, model=m, record_every=25)

    batch()  # compile / load cache
    simulate(vehicles[0], surfaces[0], torque, 1.0, 1e-3)
    t_batch = _best(batch)
    t_loop = _best(loop, 1)

    spec = SweepSpec(surfaces=("concrete",), n_samples=256, chunk_size=32,
                     K_std_s_per_m=0.002, F0_std=0.005)  # fmt: skip
    sweep_t = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, kw in (
            ("in_process", {}),
            ("local_cluster_2_threads", {"workers": 2}),
            ("local_cluster_2_processes", {"workers": 2, "processes": True}),
        ):
            t0 = time.perf_counter()
            run_sweep(spec, Path(tmp) / name, **kw)
            sweep_t[name] = time.perf_counter() - t0
        t0 = time.perf_counter()
        res = run_roller_angle_study(ANGLES, "all", Path(tmp) / "study")
        t_study = time.perf_counter() - t0
        t0 = time.perf_counter()
        run_errata(Path(tmp) / "errata")
        t_errata = time.perf_counter() - t0

    out = {
        "machine_cpus": os.cpu_count(),
        "paper_case_vehicles": n,
        "paper_case_steps": 25000,
        "batch_kernel_s": t_batch,
        "baseline_simulate_loop_s": t_loop,
        "speedup_batch_vs_loop": t_loop / t_batch,
        "vehicle_steps_per_s_batch": n * 25000 / t_batch,
        "sweep_256_draws_s": sweep_t,
        "roller_angle_study_total_s": t_study,
        "roller_angle_study_stages_s": res.timings_s,
        "errata_total_s": t_errata,
    }
    print(f"paper case, {n} vehicles x 25000 steps:")
    print(f"  batch kernel           {t_batch:8.3f} s")
    print(f"  baseline simulate loop {t_loop:8.3f} s  (x{t_loop / t_batch:.1f})")
    for k, v in sweep_t.items():
        print(f"  sweep 256 draws, {k:26s} {v:7.2f} s")
    print(f"  roller-angle study (7 angles x 4 surfaces x 2 models, figures) {t_study:.2f} s")
    print(f"  errata report (7 errata, figures) {t_errata:.2f} s")
    merge_results("study", out)
    return out


if __name__ == "__main__":
    main()
