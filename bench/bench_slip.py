"""Benchmark: the model ``slip`` (wheel spins as states, contact slip along the roller axes).

Measured in one run, beside scipy's ``solve_ivp`` of the same right-hand side as baseline:

* one vehicle at dt = 1 ms, after warm-up: simulated seconds per wall second of the bare
  compiled kernel (``run_slip_batch``) and of ``simulate_slip`` (packing, integration and
  every output signal); target (issue 10) >= 2,000;
* a batch of 1,000 vehicles (roller angles 30..60 deg, unequal torques), threaded:
  vehicle-steps per second;
* the exact model's compiled RK4 kernel on the same run, timed interleaved with the slip
  kernel, in wall time and in process (CPU) time: on a shared machine the CPU time and
  the ratio of the two kernels are steadier than either wall-time rate;
* scipy ``solve_ivp`` of ``slip_rhs`` (the compiled right-hand side, called from Python):
  DOP853 at the reference tolerances of ``simulate_slip(method="reference")`` (rtol 1e-10,
  atol 1e-12), RK45 at its default tolerances and Radau (implicit, for the stiff law) at
  rtol 1e-6, each over 2 s (the explicit ones need steps below the contact's 0.1 ms time
  constant), sampled on the same 1 ms grid.

The run: the paper's vehicle (Table 1, 45 deg) on the concrete preset, from rest, constant
unequal torques (0.09, 0.12, 0.09, 0.12) N m and the default (illustrative) roller losses,
as in bench_core.py.

Prints a table only (nothing is written). Run: ``python bench/bench_slip.py`` (~1 minute).
"""

from __future__ import annotations

import time

import numpy as np
from scipy.integrate import solve_ivp

from mecanum.drive import TorqueSchedule
from mecanum.dynamics import integrate as exact_integrate
from mecanum.dynamics.slip import pack_slip, run_slip_batch, simulate_slip, slip_rhs
from mecanum.simulate import prepare, simulate, simulate_batch
from mecanum.surface import SURFACE_PRESETS
from mecanum.vehicle import paper_table_1

DURATION_S = 20.0
DT_S = 1e-3
SCIPY_DURATION_S = 2.0
TORQUES = np.array([0.09, 0.12, 0.09, 0.12])  # N m, as bench_core.py
BATCH_N = 1_000
BATCH_DURATION_S = 2.0
REPEATS = 5
TARGET_SIM_S_PER_S = 2_000.0  # issue 10


def _best(fn, repeats: int = REPEATS, clock=time.perf_counter) -> float:
    times = []
    for _ in range(repeats):
        t0 = clock()
        fn()
        times.append(clock() - t0)
    return min(times)


def main() -> None:
    veh = paper_table_1()
    floor = SURFACE_PRESETS["concrete"]
    params = pack_slip(veh, floor, DT_S)
    sched = TorqueSchedule.constant(TORQUES)
    s0 = np.zeros((1, 10))
    n_steps = int(round(DURATION_S / DT_S))

    def kernel_run():
        run_slip_batch(s0, 0.0, DT_S, n_steps, 1, sched.times_s, sched.torques_Nm, params[None])

    t_compile0 = time.perf_counter()
    run_slip_batch(s0, 0.0, DT_S, 10, 1, sched.times_s, sched.torques_Nm, params[None])
    simulate_slip(veh, floor, TORQUES, 0.01)
    t_first = time.perf_counter() - t_compile0
    _, exact_params, _ = prepare(veh, floor, "exact", DT_S)
    e0 = np.zeros((1, 6))

    def exact_run():
        exact_integrate.run_batch(
            e0, 0.0, DT_S, n_steps, 1, sched.times_s, sched.torques_Nm, exact_params[None]
        )

    exact_run()
    pairs = []
    cpu_pairs = []
    for _ in range(REPEATS):  # interleaved, so that both see the same machine load
        pairs.append((_best(kernel_run, 1), _best(exact_run, 1)))
        cpu = time.process_time
        cpu_pairs.append((_best(kernel_run, 1, cpu), _best(exact_run, 1, cpu)))
    t_kernel = min(a for a, _ in pairs)
    t_exact = min(b for _, b in pairs)
    ratio_exact = float(np.median([b / a for a, b in pairs]))
    cpu_kernel = min(a for a, _ in cpu_pairs)
    cpu_exact = min(b for _, b in cpu_pairs)
    t_sim = _best(lambda: simulate_slip(veh, floor, TORQUES, DURATION_S, DT_S))
    t_api = _best(lambda: simulate(veh, floor, TORQUES, DURATION_S, DT_S, model="slip"))

    rng = np.random.default_rng(1)
    vehicles = [paper_table_1(rng.uniform(30.0, 60.0, 4)) for _ in range(BATCH_N)]
    bparams = np.stack([pack_slip(v, floor, DT_S) for v in vehicles])
    btq = rng.uniform(0.08, 0.15, (BATCH_N, 1, 4))
    bs0 = np.zeros((BATCH_N, 10))
    b_steps = int(round(BATCH_DURATION_S / DT_S))
    record = b_steps  # keep the end only: the kernel, not the memory traffic

    def batch_run():
        run_slip_batch(bs0, 0.0, DT_S, b_steps, record, np.zeros(1), btq, bparams)

    batch_run()
    t_batch = _best(batch_run, 3)

    def batch_api():  # the registry's path: simulate_batch(model="slip"), lazy results
        simulate_batch(
            vehicles, floor, btq[:, 0], BATCH_DURATION_S, DT_S, model="slip", record_every=record
        )

    t_batch_api = _best(batch_api, 2)

    t_eval = np.arange(int(round(SCIPY_DURATION_S / DT_S)) + 1) * DT_S
    m = TORQUES.copy()

    def rhs(t, y):
        return slip_rhs(y, m, params)

    scipy_rows = []
    for method, kw in (
        ("DOP853", {"rtol": 1e-10, "atol": 1e-12}),
        ("RK45", {}),
        ("Radau", {"rtol": 1e-6, "atol": 1e-9}),
    ):
        t0 = time.perf_counter()
        sol = solve_ivp(rhs, (0.0, SCIPY_DURATION_S), s0[0], method=method, t_eval=t_eval, **kw)
        dt_wall = time.perf_counter() - t0
        scipy_rows.append((method, kw, SCIPY_DURATION_S / dt_wall, sol.nfev, sol.success))

    rate_kernel = DURATION_S / t_kernel
    rate_sim = DURATION_S / t_sim
    print(f"model slip, {DURATION_S:g} s at dt = {DT_S * 1e3:g} ms, paper vehicle on concrete")
    print(f"  first call (compile or cache load): {t_first:.2f} s")
    print(f"  compiled kernel:        {rate_kernel:10,.0f} simulated s per wall s")
    print(
        f"  exact model's RK4 kernel, same run, interleaved: {DURATION_S / t_exact:,.0f} "
        f"sim-s/s; slip / exact speed (median of pairs): {ratio_exact:.2f}"
    )
    print(
        f"  per CPU second (process time; steadier on a shared machine): slip "
        f"{DURATION_S / cpu_kernel:,.0f}, exact {DURATION_S / cpu_exact:,.0f} sim-s per CPU s "
        f"(ratio {cpu_exact / cpu_kernel:.2f}); target >= {TARGET_SIM_S_PER_S:,.0f}: "
        f"{'met' if DURATION_S / cpu_kernel >= TARGET_SIM_S_PER_S else 'NOT met'}"
    )
    print(f"  simulate_slip (all):    {rate_sim:10,.0f} simulated s per wall s")
    print(f"  simulate(model='slip'): {DURATION_S / t_api:10,.0f} simulated s per wall s")
    print(f"  batch {BATCH_N} vehicles:    {BATCH_N * b_steps / t_batch:10.3g} vehicle-steps per s")
    print(
        f"  simulate_batch(model='slip'), {BATCH_N} vehicles incl. set-up: "
        f"{BATCH_N * b_steps / t_batch_api:.3g} vehicle-steps per s "
        f"({BATCH_N * BATCH_DURATION_S / t_batch_api:,.0f} simulated vehicle-s per wall s)"
    )
    print("  baseline, scipy solve_ivp of slip_rhs (same RHS, 1 ms output grid):")
    for method, kw, rate, nfev, ok in scipy_rows:
        tol = ", ".join(f"{k} {v:g}" for k, v in kw.items()) or "default tolerances"
        ratio = rate_kernel / rate
        print(
            f"    {method:6s} ({tol}): {rate:10,.1f} sim-s/s, {nfev:,} evaluations"
            f"{'' if ok else ' (FAILED)'}; kernel is {ratio:,.0f}x faster"
        )
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _results import merge_results

    merge_results(
        "slip",
        {
            "duration_s": DURATION_S,
            "kernel_sim_s_per_wall_s": rate_kernel,
            "kernel_sim_s_per_cpu_s": DURATION_S / cpu_kernel,
            "exact_kernel_same_run_sim_s_per_wall_s": DURATION_S / t_exact,
            "simulate_sim_s_per_wall_s": DURATION_S / t_api,
            "batch_vehicles": BATCH_N,
            "batch_kernel_vehicle_steps_per_s": BATCH_N * b_steps / t_batch,
            "simulate_batch_vehicle_steps_per_s": BATCH_N * b_steps / t_batch_api,
            "scipy": {m: {"sim_s_per_wall_s": r, "nfev": n} for m, _, r, n, _ in scipy_rows},
        },
    )


if __name__ == "__main__":
    main()
