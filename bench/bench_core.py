"""Benchmark: the core integrator (exact model, fixed-step RK4, compiled batch kernel).

Measured in one run, beside scipy's ``solve_ivp`` as the baseline:

* one vehicle, 20 s at dt = 1 ms (20,000 RK4 steps), after warm-up: simulated seconds per
  wall second of the bare kernel (``mecanum.dynamics.integrate.run_batch``) and of the full
  ``simulate()`` call (model set-up, integration, the result and its validity check; the
  derived signals are made when first read), the two called alternately with the same
  call without its validity check (the check's share); target >= 5,000 end to end
  (issue 15);
* a batch of 10,000 vehicles (roller angles 30..60 deg, unequal torques): vehicle-steps per
  second of the kernel and of ``simulate_batch`` (lazy per-vehicle results); target >= 2e7 on a
  2-core machine;
* first-call compile time: a fresh interpreter with an empty numba cache directory
  (``NUMBA_CACHE_DIR``) against one that finds the cache;
* scipy ``solve_ivp`` for the same 20 s run, RK45 at its default tolerances and DOP853 at
  the reference tolerances of ``simulate(method="reference")`` (rtol 1e-11, atol 1e-12),
  with the same compiled right-hand side and output on the same 1 ms grid.

The run: the paper's vehicle (Table 1, 45 deg) on the concrete preset, from rest, constant
unequal torques (0.09, 0.12, 0.09, 0.12) N m (our choice: above breakaway, a left turn, so
that every term of the model works).

Prints a table and merges ``{"core": {...}}`` into ``bench/results.json``.
Run: ``python bench/bench_core.py`` (about 1 minute).
"""

from __future__ import annotations

import sys as _sys
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

import numba as nb
import numpy as np
from scipy.integrate import solve_ivp

from _results import merge_results  # noqa: E402
from mecanum.drive import TorqueSchedule
from mecanum.dynamics import get_model
from mecanum.dynamics import kernel as K
from mecanum.dynamics.integrate import run_batch
from mecanum.simulate import prepare, simulate, simulate_batch
from mecanum.surface import SURFACE_PRESETS
from mecanum.vehicle import paper_table_1

DURATION_S = 20.0
DT_S = 1e-3
TORQUES = np.array([0.09, 0.12, 0.09, 0.12])  # N m, our choice (see module docstring)
BATCH_N = 10_000
BATCH_DURATION_S = 2.0  # our choice: 2e7 vehicle-steps per repeat, ~1 s
REPEATS = 5
SINGLE_REPEATS = 21  # our choice: a single run is ~5 ms, and the machine may be shared
TARGET_SIM_S_PER_S = 5_000.0  # issue 2 target
TARGET_VEHICLE_STEPS_PER_S = 2e7  # issue 2 target (2 cores), end to end (issue 15)
TARGET_BLOCKED_KERNEL = 4e7  # issue 15: the blocked kernel alone

_COLD_SCRIPT = """
import time
t0 = time.perf_counter()
import numpy as np
from mecanum.simulate import simulate
from mecanum.surface import SURFACE_PRESETS
from mecanum.vehicle import paper_table_1
t1 = time.perf_counter()
simulate(paper_table_1(), SURFACE_PRESETS["concrete"], [0.09, 0.12, 0.09, 0.12], 0.1, 1e-3)
t2 = time.perf_counter()
print(t1 - t0, t2 - t1)
"""


def _best_and_median(fn, repeats: int = REPEATS) -> tuple[float, float]:
    """(best, median) wall time of ``fn()`` over ``repeats`` calls [s]."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times), statistics.median(times)


def _first_call(cache_dir: str | None) -> tuple[float, float]:
    """(import time, first simulate() time) [s] in a fresh interpreter."""
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    out = subprocess.run(
        [sys.executable, "-c", _COLD_SCRIPT], env=env, capture_output=True, text=True, check=True
    )
    a, b = out.stdout.split()
    return float(a), float(b)


def bench_single(veh, surf) -> dict:
    """One vehicle, 20 s at 1 ms: bare kernel and full simulate()."""
    n_steps = int(round(DURATION_S / DT_S))
    _, params, _ = prepare(veh, surf, "exact", DT_S)
    sched = TorqueSchedule.constant(TORQUES)
    s0 = np.zeros((1, 6))

    def kernel():
        run_batch(s0, 0.0, DT_S, n_steps, 1, sched.times_s, sched.torques_Nm, params[None])

    def full():
        simulate(veh, surf, TORQUES, DURATION_S, DT_S)

    def unchecked():  # the same call without its validity check: the check's share
        simulate(veh, surf, TORQUES, DURATION_S, DT_S, check_validity=False)

    kernel()
    full()  # warm-up (compiled code loaded)
    unchecked()
    # interleaved, so that the kernel and the whole call see the same machine load
    k_times, f_times, u_times = [], [], []
    for _ in range(SINGLE_REPEATS):
        for fn, times in ((kernel, k_times), (full, f_times), (unchecked, u_times)):
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
    k_best, k_med = min(k_times), statistics.median(k_times)
    f_best, f_med = min(f_times), statistics.median(f_times)
    u_med = statistics.median(u_times)
    return {
        "steps": n_steps,
        "repeats": SINGLE_REPEATS,
        "kernel_wall_s": {"best": k_best, "median": k_med},
        "simulate_wall_s": {"best": f_best, "median": f_med},
        # the whole call's cost beyond the kernel: set-up, the result object, the validity
        # check
        "simulate_beyond_kernel_s": f_med - k_med,
        # of which the validity check (medians of the call with and without it)
        "simulate_validity_check_s": f_med - u_med,
        "simulate_unchecked_wall_s": {"best": min(u_times), "median": u_med},
        "kernel_sim_s_per_wall_s": DURATION_S / k_med,
        "simulate_sim_s_per_wall_s": DURATION_S / f_med,
        "kernel_steps_per_s": n_steps / k_med,
        "kernel_us_per_step": k_med / n_steps * 1e6,
    }


def bench_scipy(veh, surf) -> dict:
    """solve_ivp on the same run: RK45 defaults and DOP853 at the reference tolerances."""
    _, params, _ = prepare(veh, surf, "exact", DT_S)
    t_eval = np.arange(int(round(DURATION_S / DT_S)) + 1) * DT_S
    ds = np.empty(6)

    def rhs(t, y):
        K.deriv(y, TORQUES, params, ds)
        return ds.copy()

    out = {}
    for name, kw in (
        ("RK45_default_tol", dict(method="RK45")),
        ("DOP853_rtol1e-11_atol1e-12", dict(method="DOP853", rtol=1e-11, atol=1e-12)),
    ):
        sol = None

        def run(kw=kw):
            nonlocal sol
            sol = solve_ivp(rhs, (0.0, DURATION_S), np.zeros(6), t_eval=t_eval, **kw)

        run()
        best, med = _best_and_median(run, repeats=3)
        out[name] = {
            "wall_s": {"best": best, "median": med},
            "sim_s_per_wall_s": DURATION_S / med,
            "rhs_evaluations": int(sol.nfev),
            "final_state": sol.y[:, -1].tolist(),
        }
    return out


def bench_batch(surf) -> dict:
    """10,000 vehicles: kernel and simulate_batch (lazy results)."""
    rng = np.random.default_rng(0)
    angles = rng.uniform(30.0, 60.0, BATCH_N)
    base = paper_table_1()
    vehicles = [base.with_roller_angles(np.radians(a)) for a in angles]
    torques = TORQUES * rng.uniform(0.9, 1.3, (BATCH_N, 4))
    n_steps = int(round(BATCH_DURATION_S / DT_S))
    t0 = time.perf_counter()
    params_loop = np.stack([prepare(v, surf, "exact", DT_S)[1] for v in vehicles])
    t_prepare_loop = time.perf_counter() - t0
    prepare_times = []
    for _ in range(3):  # best of 3: the first call also pays numpy's first-use costs
        t0 = time.perf_counter()
        params, _ = get_model("exact").prepare_batch(vehicles, [surf] * BATCH_N, DT_S)
        prepare_times.append(time.perf_counter() - t0)
    t_prepare = min(prepare_times)
    assert np.allclose(params, params_loop, rtol=1e-12, atol=1e-14)
    sched = TorqueSchedule.constant(torques)
    s0 = np.zeros((BATCH_N, 6))

    def kernel():
        run_batch(s0, 0.0, DT_S, n_steps, n_steps, sched.times_s, sched.torques_Nm, params)

    def api():
        simulate_batch(
            vehicles,
            surf,
            torques,
            BATCH_DURATION_S,
            DT_S,
            record_every=n_steps,
            postprocess=False,
        )

    kernel()
    # interleaved, so that the kernel and the whole call see the same machine load
    k_times, a_times = [], []
    for _ in range(REPEATS):
        for fn, times in ((kernel, k_times), (api, a_times)):
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
    k_best, k_med = min(k_times), statistics.median(k_times)
    a_best, a_med = min(a_times), statistics.median(a_times)
    work = BATCH_N * n_steps
    return {
        "vehicles": BATCH_N,
        "steps": n_steps,
        "threads": nb.get_num_threads(),
        "prepare_wall_s": t_prepare,
        "prepare_one_by_one_wall_s": t_prepare_loop,
        "kernel_wall_s": {"best": k_best, "median": k_med},
        "kernel_vehicle_steps_per_s": work / k_med,
        "simulate_batch_wall_s": {"best": a_best, "median": a_med},
        "simulate_batch_vehicle_steps_per_s": work / a_med,
        # the whole call's cost beyond the kernel: set-up, gathering, the result object
        "simulate_batch_beyond_kernel_s": a_med - k_med,
    }


def bench_compile() -> dict:
    """First-call times in fresh interpreters: empty numba cache vs the normal cache."""
    with tempfile.TemporaryDirectory() as empty:
        cold_import, cold_call = _first_call(empty)
    _first_call(None)  # make sure the normal cache is populated
    warm_import, warm_call = _first_call(None)
    return {
        "cold_import_s": cold_import,
        "cold_first_call_s": cold_call,
        "cached_import_s": warm_import,
        "cached_first_call_s": warm_call,
        "compile_s": (cold_import + cold_call) - (warm_import + warm_call),
    }


def main() -> dict:
    load_before = os.getloadavg()[0]
    veh = paper_table_1()
    surf = SURFACE_PRESETS["concrete"]
    single = bench_single(veh, surf)
    scipy_res = bench_scipy(veh, surf)
    batch = bench_batch(surf)
    compile_res = bench_compile()
    k_rate = single["kernel_sim_s_per_wall_s"]
    f_rate = single["simulate_sim_s_per_wall_s"]
    for v in scipy_res.values():
        v["kernel_speedup"] = k_rate / v["sim_s_per_wall_s"]
        v["simulate_speedup"] = f_rate / v["sim_s_per_wall_s"]
    res = {
        "machine": {
            "python": platform.python_version(),
            "numba": nb.__version__,
            "cpu_count": os.cpu_count(),
            "processor": platform.processor() or platform.machine(),
            # the machine may be shared: the 1-minute load average before and after the run
            "load_average_1min_before_after": [load_before, os.getloadavg()[0]],
        },
        "case": "paper Table 1 vehicle, 45 deg, concrete, torques (0.09, 0.12, 0.09, 0.12) N m",
        "single_20s_dt1ms": single,
        "scipy_solve_ivp_20s": scipy_res,
        "batch_10000": batch,
        "compile": compile_res,
        "targets": {
            "sim_s_per_wall_s": TARGET_SIM_S_PER_S,
            "vehicle_steps_per_s": TARGET_VEHICLE_STEPS_PER_S,
            "kernel_meets_single_target": k_rate >= TARGET_SIM_S_PER_S,
            "simulate_meets_single_target": f_rate >= TARGET_SIM_S_PER_S,
            "batch_meets_target": (
                batch["simulate_batch_vehicle_steps_per_s"] >= TARGET_VEHICLE_STEPS_PER_S
            ),
            "blocked_kernel_vehicle_steps_per_s": TARGET_BLOCKED_KERNEL,
            "blocked_kernel_meets_target": (
                batch["kernel_vehicle_steps_per_s"] >= TARGET_BLOCKED_KERNEL
            ),
        },
    }
    _print_table(res)
    merge_results("core", res)
    return res


def _print_table(res: dict) -> None:
    s = res["single_20s_dt1ms"]
    b = res["batch_10000"]
    c = res["compile"]
    rows = [
        ("single 20 s @ 1 ms: kernel", f"{s['kernel_sim_s_per_wall_s']:,.0f} sim-s/s", "1x"),
        (
            "single 20 s @ 1 ms: simulate()",
            f"{s['simulate_sim_s_per_wall_s']:,.0f} sim-s/s",
            f"{s['simulate_sim_s_per_wall_s'] / s['kernel_sim_s_per_wall_s']:.2f}x (beyond the "
            f"kernel {s['simulate_beyond_kernel_s'] * 1e3:.2f} ms per call, of which the "
            f"validity check {s['simulate_validity_check_s'] * 1e3:.2f} ms; medians of "
            f"{s['repeats']} alternating calls)",
        ),
    ]
    for name, v in res["scipy_solve_ivp_20s"].items():
        rows.append(
            (
                f"baseline solve_ivp {name}",
                f"{v['sim_s_per_wall_s']:,.0f} sim-s/s",
                f"kernel {v['kernel_speedup']:,.0f}x faster, simulate "
                f"{v['simulate_speedup']:,.0f}x ({v['rhs_evaluations']} rhs)",
            )
        )
    rows += [
        (
            f"batch {b['vehicles']:,} x {b['steps']} steps: kernel ({b['threads']} threads)",
            f"{b['kernel_vehicle_steps_per_s']:.3g} veh-steps/s",
            f"target {TARGET_BLOCKED_KERNEL:.0e}",
        ),
        (
            "batch: simulate_batch (lazy results)",
            f"{b['simulate_batch_vehicle_steps_per_s']:.3g} veh-steps/s target "
            f"{TARGET_VEHICLE_STEPS_PER_S:.0e}",
            f"(beyond the kernel {b['simulate_batch_beyond_kernel_s']:.2f} s; set-up of "
            f"{b['vehicles']:,} vehicles {b['prepare_wall_s']:.2f} s batched, "
            f"{b['prepare_one_by_one_wall_s']:.2f} s one by one)",
        ),
        (
            "first call, empty numba cache",
            f"{c['cold_import_s'] + c['cold_first_call_s']:.2f} s",
            f"cached: {c['cached_import_s'] + c['cached_first_call_s']:.2f} s "
            f"(compile ~{c['compile_s']:.1f} s)",
        ),
    ]
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    print(f"{'measurement':<{w0}}  {'value':>{w1}}  comparison")
    for a, v, cmp_ in rows:
        print(f"{a:<{w0}}  {v:>{w1}}  {cmp_}")
    print(f"load average (1 min) before/after: {res['machine']['load_average_1min_before_after']}")
    print(
        f"targets: single >= {res['targets']['sim_s_per_wall_s']:,.0f} sim-s/s: kernel "
        f"{res['targets']['kernel_meets_single_target']}, simulate "
        f"{res['targets']['simulate_meets_single_target']}; batch simulate_batch "
        f"{res['targets']['batch_meets_target']}, blocked kernel "
        f"{res['targets']['blocked_kernel_meets_target']}"
    )


if __name__ == "__main__":
    main()
