"""How the cost of ``simulate_batch`` grows: wall time and peak memory against the number of
vehicles (1 to 1e5), the simulated duration and ``record_every``; and what recording costs
per recorded value.

    python bench/bench_scaling.py [--max-vehicles 100000] [--plot docs/img/scaling.png]

Every run: the paper's vehicle on concrete, 0.1 N m per wheel, exact model, dt = 1 ms
(vehicles differ in mass, so that their preparation is not shared). Each measurement runs
in a fresh process (so that one peak does not hide another): wall time of the
``simulate_batch`` call (compiled kernels warm: one small call first), its peak resident
memory above the process before the call (``ru_maxrss``, Linux) and its peak traced
allocation (tracemalloc, which numpy reports to). The recorded values are
``n_rec x N x 6`` states; bytes per recorded value = traced peak / that count, which
includes the stuck flags (1 byte per vehicle-sample, 1/6 byte a value) and the per-vehicle
set-up (vehicles, prepared parameter rows: it dominates short runs of many vehicles); the
marginal cost, the slope of the peak against the recorded values over the duration series,
is what recording itself costs.

The baseline in the same run is the kernel's own output (``n_rec x N x 6 x 8`` bytes):
a ratio of 1.0 means no copy beyond it.

Results merge into bench/results.json under "scaling"; ``--plot`` writes a log-log figure.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import dataclasses, json, resource, sys, time, tracemalloc
import numpy as np
import mecanum as mc
n, duration, rec = int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
base = mc.paper_table_1()
masses = np.linspace(6.0, 8.0, n)
vehicles = [dataclasses.replace(base, mass_kg=float(m)) for m in masses]
floor = mc.surface_preset("concrete")
mc.simulate_batch(vehicles[:2], floor, [0.1] * 4, 0.01, 1e-3)  # warm: kernels loaded
rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
tracemalloc.start()
t0 = time.perf_counter()
b = mc.simulate_batch(vehicles, floor, [0.1] * 4, duration, 1e-3, record_every=rec)
wall = time.perf_counter() - t0
traced = tracemalloc.get_traced_memory()[1]
tracemalloc.stop()
rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
values = b.states.size
print(json.dumps({
    "vehicles": n, "duration_s": duration, "record_every": rec,
    "steps": int(round(duration / 1e-3)), "recorded_values": int(values),
    "wall_s": wall, "vehicle_steps_per_s": n * round(duration / 1e-3) / wall,
    "peak_traced_bytes": traced, "peak_rss_increase_bytes": max(0, rss1 - rss0),
    "states_bytes (baseline)": int(b.states.nbytes),
    "bytes_per_recorded_value": traced / values,
}))
"""


def measure(n: int, duration: float, rec: int) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT / "src") + os.pathsep + env.get("PYTHONPATH", "")
    env["MECANUM_MEMORY_LIMIT"] = "none"
    out = subprocess.run(
        [sys.executable, "-c", CHILD, str(n), str(duration), str(rec)],
        check=True,
        capture_output=True,
        text=True,
        env=env,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def plot(res: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")  # a script, not the library: it may choose its backend
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 4), constrained_layout=True)
    for ax, key, xlab in zip(
        axes,
        ("vehicles", "duration", "record_every"),
        ("vehicles N", "simulated duration [s]", "record_every k"),
    ):
        rows = res[key]["runs"]
        x = [r[res[key]["x"]] for r in rows]
        ax.loglog(x, [r["wall_s"] for r in rows], "o-", label="wall time [s]")
        ax.loglog(x, [r["peak_traced_bytes"] / 1e6 for r in rows], "s--", label="peak memory [MB]")
        ax.set_xlabel(xlab)
        ax.set_ylabel("wall time [s] / peak memory [MB]")
        ax.set_title(res[key]["title"])
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    fig.suptitle("simulate_batch scaling (exact model, dt = 1 ms, 2 cores)")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-vehicles", type=int, default=100_000)
    ap.add_argument("--plot", type=Path, default=ROOT / "docs" / "img" / "scaling.png")
    ap.add_argument(
        "--replot", action="store_true", help="only redraw the figure from bench/results.json"
    )
    args = ap.parse_args()
    if args.replot:
        plot(json.loads((ROOT / "bench" / "results.json").read_text())["scaling"], args.plot)
        return
    ns = [n for n in (1, 10, 100, 1_000, 10_000, 100_000) if n <= args.max_vehicles]
    res: dict = {}
    # vehicles: 0.2 s each (our choice: 1e5 vehicles x 200 steps stays a few seconds)
    res["vehicles"] = {
        "title": "against the number of vehicles (0.2 s)",
        "x": "vehicles",
        "runs": [measure(n, 0.2, 1) for n in ns],
    }
    res["duration"] = {
        "title": "against duration (100 vehicles)",
        "x": "duration_s",
        "runs": [measure(100, d, 1) for d in (0.1, 1.0, 10.0, 30.0)],
    }
    res["record_every"] = {
        "title": "against record_every (1,000 vehicles, 2 s)",
        "x": "record_every",
        "runs": [measure(1000, 2.0, k) for k in (1, 10, 100, 1000)],
    }
    for key in ("vehicles", "duration", "record_every"):
        print(res[key]["title"])
        print(f"  {'N':>7} {'dur':>6} {'rec':>5} {'wall s':>9} {'veh-steps/s':>12} "
              f"{'peak MB':>9} {'states MB':>10} {'B/value':>8}")  # fmt: skip
        for r in res[key]["runs"]:
            print(
                f"  {r['vehicles']:7d} {r['duration_s']:6g} {r['record_every']:5d} "
                f"{r['wall_s']:9.4f} {r['vehicle_steps_per_s']:12.3g} "
                f"{r['peak_traced_bytes'] / 1e6:9.2f} {r['states_bytes (baseline)'] / 1e6:10.2f} "
                f"{r['bytes_per_recorded_value']:8.2f}"
            )
    # what one more recorded value costs: the slope of the peak against the recorded values
    # between the two longest runs of the duration series (the per-vehicle set-up, which
    # dominates short runs of many vehicles, cancels)
    a, b = res["duration"]["runs"][-2:]
    res["marginal_bytes_per_recorded_value"] = (b["peak_traced_bytes"] - a["peak_traced_bytes"]) / (
        b["recorded_values"] - a["recorded_values"]
    )
    print(
        "bytes per recorded value, marginal (peak slope over the duration series): "
        f"{res['marginal_bytes_per_recorded_value']:.2f} (the states alone: 8, the stuck flags "
        "1/6)"
    )
    res["cpu_count"] = os.cpu_count()
    if args.plot:
        plot(res, args.plot)
        res["plot"] = str(args.plot.relative_to(ROOT)) if args.plot.is_relative_to(ROOT) else None
        print("wrote", args.plot)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _results import merge_results

    merge_results("scaling", res)


if __name__ == "__main__":
    main()
