"""Benchmark of what a user waits for: ``mecanum simulate examples/longitudinal.toml`` as a
whole command (a new process each time, wall time, warm: compiled kernels cached), beside
the previous way of writing its output measured in the same run:

* ``new``: the command as it is (CSV by :mod:`mecanum.tablefile`, no plots);
* ``new --plots``: the same with the three PNG figures;
* ``baseline``: the same run, summary and files written as the command did before (pandas
  ``DataFrame.to_csv(float_format="%.10g")`` and the three figures, in one process);
* the CSV writers alone, in this process, on the same 25,001-row table: pandas ``to_csv``
  against ``tablefile.csv_bytes`` (compiled) and Python's printf per row;
* ``python -c "import mecanum.cli"``: the start-up the command pays before it runs.

    python bench/bench_cli.py [--repeat 3]

Prints the figures (median of ``--repeat`` runs) and merges them into bench/results.json
under "cli".
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "examples" / "longitudinal.toml"

BASELINE = """
import json, sys
import pandas as pd
import mecanum
from mecanum.config import load_scenario
from mecanum.plots import save
from mecanum.plots.core import plot_path, plot_speeds, plot_wheels
out = sys.argv[1]
sc = load_scenario(sys.argv[2])
tr = mecanum.simulate(sc.build_vehicle(), sc.build_surface(), sc.build_drive(), sc.duration_s,
                      sc.dt_s, check_validity=False)
s = tr.summary()
open(out + "/trajectory.csv", "w").write(tr.to_dataframe().to_csv(index=False,
                                                                float_format="%.10g"))
json.dump(s, open(out + "/summary.json", "w"), default=str)
save(plot_speeds(tr, "speeds"), out + "/speeds.png")
save(plot_path(tr, "path"), out + "/path.png")
save(plot_wheels(tr), out + "/wheels.png")
"""


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT / "src") + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _wall(cmd: list[str], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, env=_env(), stdout=subprocess.DEVNULL)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def writers(repeat: int) -> dict[str, float]:
    import mecanum
    from mecanum.config import load_scenario
    from mecanum.tablefile import csv_bytes, csv_header, csv_rows_printf

    sc = load_scenario(SCENARIO)
    tr = mecanum.simulate(
        sc.build_vehicle(), sc.build_surface(), sc.build_drive(), sc.duration_s, sc.dt_s
    )
    cols = tr.to_columns()
    df = tr.to_dataframe()
    t_pd, t_new, t_printf = [], [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        df.to_csv(index=False, float_format="%.10g")
        t_pd.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        csv_bytes(cols)
        t_new.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        csv_header(cols) + csv_rows_printf(cols)
        t_printf.append(time.perf_counter() - t0)
    return {
        "rows": int(tr.t.size),
        "columns": len(cols),
        "pandas_to_csv_s (baseline)": statistics.median(t_pd),
        "tablefile_csv_bytes_s": statistics.median(t_new),
        "python_printf_rows_s": statistics.median(t_printf),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    py = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        cmd = [py, "-m", "mecanum", "simulate", str(SCENARIO), "--out", str(out)]
        subprocess.run(cmd, check=True, env=_env(), stdout=subprocess.DEVNULL)  # warm caches
        base_out = Path(tmp) / "base"
        base_out.mkdir()
        base = [py, "-c", BASELINE, str(base_out), str(SCENARIO)]
        res = {
            "scenario": SCENARIO.name,
            "command_s": _wall(cmd, args.repeat),
            "command_with_plots_s": _wall([*cmd, "--plots"], args.repeat),
            "baseline_pandas_csv_and_plots_s": _wall(base, args.repeat),
            "import_mecanum_cli_s": _wall([py, "-c", "import mecanum.cli"], args.repeat),
            "python_startup_s": _wall([py, "-c", "pass"], args.repeat),
            "csv_bytes": (out / "trajectory.csv").stat().st_size,
        }
    res.update(writers(args.repeat))
    res["cpu_count"] = os.cpu_count()
    for k, v in res.items():
        print(f"{k:40s} {v:.3f}" if isinstance(v, float) else f"{k:40s} {v}")
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _results import merge_results

    merge_results("cli", res)


if __name__ == "__main__":
    main()
