"""Speed of the identification: one coast-down trial by the closed form (used by the fit)
beside solve_ivp and beside mecanum.simulate (the baselines, measured in the same run), and
the whole identification of the shipped synthetic data set.

    python bench/bench_identify.py
"""

from __future__ import annotations

import sys as _sys
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
import math
import time
from pathlib import Path

import numpy as np

from _results import merge_results  # noqa: E402
from mecanum import SURFACE_PRESETS, paper_table_1
from mecanum.identify import coastdown as cd
from mecanum.identify import coastdown_energy, coastdown_model, identify, load_trials
from mecanum.identify.synthetic import coastdown_truth_simulate

ROOT = Path(__file__).resolve().parents[1]


def _best(fn, repeat: int = 5, number: int = 1) -> float:
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


def main() -> None:
    veh = paper_table_1()
    line = cd.StraightLine.from_vehicle(veh)
    s = SURFACE_PRESETS["concrete"]
    a, sd = math.radians(10.0), 0.7
    sin_a = np.array([math.sin(a)])
    sd_a = np.array([sd])
    coastdown_truth_simulate(veh, s, a, sd)  # compile / warm up
    t_closed = _best(lambda: cd.predict(line, s.rolling_K_s_per_m, s.rolling_F0, sin_a, sd_a),
                     number=200)  # fmt: skip
    t_ivp = _best(lambda: cd.simulate_trial(line, s.rolling_K_s_per_m, s.rolling_F0, a, sd))
    t_sim = _best(lambda: coastdown_truth_simulate(veh, s, a, sd))
    trials = load_trials(ROOT / "examples" / "data" / "synthetic_trials.csv")
    grp = trials[(trials["surface"] == "concrete") & (trials["method"] == "coastdown")]
    t_energy = _best(lambda: coastdown_energy(grp, veh), number=5)
    t_model = _best(lambda: coastdown_model(grp, veh))
    t_all = _best(lambda: identify(trials, veh), repeat=3)
    res = {
        "coastdown_trial_closed_form_s": t_closed,
        "coastdown_trial_solve_ivp_s (baseline)": t_ivp,
        "coastdown_trial_mecanum_simulate_s (baseline)": t_sim,
        "energy_method_15_trials_s (baseline)": t_energy,
        "model_fit_15_trials_s": t_model,
        "identify_synthetic_160_trials_s": t_all,
    }
    for k, v in res.items():
        print(f"{k:48s} {v * 1e3:10.3f} ms")
    print(f"closed form vs solve_ivp: {t_ivp / t_closed:.0f}x faster; "
          f"vs mecanum.simulate: {t_sim / t_closed:.0f}x")  # fmt: skip
    merge_results("identify", res)


if __name__ == "__main__":
    main()
