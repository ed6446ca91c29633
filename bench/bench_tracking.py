"""Benchmark: the paper's Fig. 13 closed loop (20 s sinusoid, dt 1 ms, control period 10 ms).

Measures, in the same run and after warm-up (compilation excluded):

* the fully compiled loop (``CompiledRun.run``: fuzzy inference + projection + RK4 in one numba
  function), fuzzy and PID;
* the same loop through ``mecanum.simulate.simulate()`` with the controller as a callable
  drive (the baseline: one Python call and one kernel call per control period);
* the whole ``track()`` (compiled loop + derived signals + metrics);
* ``mecanum.tune`` (CMA-ES, 4 plants x 3 cases per evaluation) with a 40-evaluation budget per
  controller: time per evaluation beside the bare compiled loops it runs (baseline), and
  the extrapolation to the CLI's default budget of 300 (goal: <= 2 minutes on 2 cores).

Target: <= 50 ms wall for the compiled 20 s run. Prints a table and merges
``{"tracking": {...}}`` into ``bench/results.json``.
"""

from __future__ import annotations

import sys as _sys
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
import platform
import statistics
import time
from pathlib import Path

from _results import merge_results  # noqa: E402
from mecanum import paper_table_1, surface_preset
from mecanum.control import trajectories as T
from mecanum.tracking import CompiledRun, TrackingController, track

RESULTS = Path(__file__).resolve().parent / "results.json"


def _time(fn, repeat: int) -> list[float]:
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def main() -> dict:
    veh = paper_table_1()
    surf = surface_preset("concrete")
    path = T.sinusoid(0.5, 5.0, 40.0)
    duration, dt = 20.0, 1e-3
    res: dict = {
        "case": "paper Fig. 13: sinusoid A 0.5 m, lambda 5 m, 20 s, dt 1 ms, control 10 ms",
        "python": platform.python_version(),
        "machine": platform.machine(),
    }
    timings: dict[str, float] = {}
    for kind in ("fuzzy", "pid"):
        ctrl = TrackingController(kind=kind)
        run = CompiledRun(veh, surf, path, ctrl, duration, dt)
        run.run()  # warm-up (compile / load cache)
        t = _time(run.run, 20)
        timings[f"compiled_loop_{kind}_ms"] = 1e3 * min(t)
        timings[f"compiled_loop_{kind}_median_ms"] = 1e3 * statistics.median(t)
        track(veh, surf, path, ctrl, duration, dt, engine="simulate")  # warm-up
        t = _time(lambda c=ctrl: track(veh, surf, path, c, duration, dt, engine="simulate"), 3)
        timings[f"simulate_callable_{kind}_ms"] = 1e3 * min(t)
        t = _time(lambda c=ctrl: track(veh, surf, path, c, duration, dt), 5)
        timings[f"track_total_{kind}_ms"] = 1e3 * min(t)
    from mecanum.tracking import load_tracking_scenario, tune

    sc = load_tracking_scenario(
        Path(__file__).resolve().parents[1] / "examples/track_sinusoid.toml"
    )
    for kind in ("fuzzy", "pid"):
        tune(sc, kind, budget=2, n_plants=1)  # warm-up
        r = tune(sc, kind, budget=40, seed=0)
        per = r.wall_time_s / r.evaluations
        timings[f"tune_{kind}_per_evaluation_ms"] = 1e3 * per
        timings[f"tune_{kind}_300_evaluations_s_extrapolated"] = 300 * per
    # baseline: the bare compiled loops of one evaluation, 4 plants x (20 + 10 + 12) s of
    # simulated time, scaled from the 20 s loop timed above
    timings["baseline_bare_loops_per_evaluation_ms"] = (
        4 * 42 / 20 * timings["compiled_loop_fuzzy_ms"]
    )
    res["timings"] = timings
    res["speedup_compiled_vs_simulate_callable_fuzzy"] = (
        timings["simulate_callable_fuzzy_ms"] / timings["compiled_loop_fuzzy_ms"]
    )
    res["target_ms"] = 50.0
    res["meets_target"] = timings["compiled_loop_fuzzy_ms"] <= 50.0
    print(f"{'path':45s} {'best [ms]':>10s}")
    for k, v in timings.items():
        print(f"{k:45s} {v:10.2f}")
    print(
        f"speed-up compiled vs simulate() callable (fuzzy): "
        f"{res['speedup_compiled_vs_simulate_callable_fuzzy']:.1f}x"
    )
    merge_results("tracking", res)
    return res


if __name__ == "__main__":
    main()
