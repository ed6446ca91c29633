"""Benchmark: one control step of a 15-rule, 2-input, 4-output Mamdani controller.

The mecanum engine (compiled numba kernel: called inside an njit loop, called once from
Python, through ``evaluate``, and per sample in a batch of 10,000) against scikit-fuzzy's
``ControlSystemSimulation`` for the same system, timed in the same run.  DESIGN.md section 5
quotes ~4.8 ms per scikit-fuzzy call and ~1.2 us for a numba Mamdani on this class of CPU;
our target is >= 1000x faster than scikit-fuzzy per control step.

Prints a table and merges ``{"fuzzy": {...}}`` into ``bench/results.json``.
Run: ``python bench/bench_fuzzy.py`` (about 20 s).
"""

from __future__ import annotations

import sys as _sys
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
import platform
import time
import warnings

import numba as nb
import numpy as np

from _results import merge_results  # noqa: E402
from mecanum.control.fuzzy import (
    FuzzySystem,
    FuzzyVariable,
    evaluate_compiled,
    rule_table,
)
from mecanum.control.fuzzy_kernel import evaluate_flat

# ---- the system (paper section 4 shape: error 5 terms, d_error 3 terms, 4 x 7 outputs) ---
E_TERMS = {
    "LTN": ("trapezoidal", -0.5, -0.5, -0.3, -0.15),
    "LTI": ("triangular", -0.3, -0.15, 0.0),
    "KL": ("triangular", -0.15, 0.0, 0.15),
    "LPI": ("triangular", 0.0, 0.15, 0.3),
    "LPN": ("trapezoidal", 0.15, 0.3, 0.5, 0.5),
}
D_TERMS = {
    "N": ("trapezoidal", -1.0, -1.0, -0.5, 0.0),
    "Z": ("triangular", -0.5, 0.0, 0.5),
    "P": ("trapezoidal", 0.0, 0.5, 1.0, 1.0),
}
O_TERMS = {
    "NL": ("triangular", -0.3, -0.3, -0.2),
    "NM": ("triangular", -0.3, -0.2, -0.05),
    "NS": ("triangular", -0.2, -0.1, 0.0),
    "Z": ("triangular", -0.1, 0.0, 0.1),
    "PS": ("triangular", 0.0, 0.1, 0.2),
    "PM": ("triangular", 0.05, 0.2, 0.3),
    "PL": ("triangular", 0.2, 0.3, 0.3),
}
OUT_NAMES = list(O_TERMS)
OUTPUTS = ["d_FL", "d_FR", "d_RL", "d_RR"]
SKF_IN_POINTS = 201  # scikit-fuzzy input universes (every breakpoint on the grid)
SKF_OUT_POINTS = 301  # scikit-fuzzy output universes (step 0.002 N m)


def _cell(e: str, d: str) -> tuple[str, ...]:
    s = {"LTN": -2, "LTI": -1, "KL": 0, "LPI": 1, "LPN": 2}[e] + {"N": -1, "Z": 0, "P": 1}[d]

    def term(k: int) -> str:
        return OUT_NAMES[max(-3, min(3, k)) + 3]

    return (term(s), term(-s), term(s + 1), term(1 - s))


TABLE = {e: {d: _cell(e, d) for d in D_TERMS} for e in E_TERMS}


def ours(**kw) -> FuzzySystem:
    e = FuzzyVariable("error", (-0.5, 0.5), E_TERMS, unit="m")
    d = FuzzyVariable("d_error", (-1.0, 1.0), D_TERMS, unit="m/s")
    outs = [FuzzyVariable(n, (-0.3, 0.3), O_TERMS, unit="N m") for n in OUTPUTS]
    return FuzzySystem([e, d], outs, rule_table("error", "d_error", TABLE, OUTPUTS), **kw)


def skfuzzy_sim(outputs: list[str] = OUTPUTS):
    import skfuzzy
    from skfuzzy import control as ctrl

    def var(cls, name, lo, hi, terms, n):
        u = np.linspace(lo, hi, n)
        v = cls(u, name)
        for t, spec in terms.items():
            f = skfuzzy.trimf if spec[0] == "triangular" else skfuzzy.trapmf
            v[t] = f(u, list(spec[1:]))
        return v

    e = var(ctrl.Antecedent, "error", -0.5, 0.5, E_TERMS, SKF_IN_POINTS)
    d = var(ctrl.Antecedent, "d_error", -1.0, 1.0, D_TERMS, SKF_IN_POINTS)
    outs = [var(ctrl.Consequent, n, -0.3, 0.3, O_TERMS, SKF_OUT_POINTS) for n in outputs]
    rules = [
        ctrl.Rule(e[a] & d[b], [o[t] for o, t in zip(outs, TABLE[a][b][: len(outputs)])])
        for a in E_TERMS
        for b in D_TERMS
    ]
    # default settings (cache=True); the timed inputs are all distinct, so every call
    # computes (cache=False would also drop skfuzzy's cached rule ordering: ~15x slower)
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))


@nb.njit(cache=True)
def _in_loop(fa, X, out, counts, ws):
    acc = 0.0
    for r in range(X.shape[0]):
        evaluate_compiled(fa, X[r], out, counts, ws)
        acc += out[0]
    return acc


def _per_call(fn, n: int, repeats: int = 3) -> float:
    """Best-of-repeats mean seconds per call of fn(k) over k = 0..n-1."""
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for k in range(n):
            fn(k)
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def main() -> dict:
    rng = np.random.default_rng(0)
    X = np.column_stack([rng.uniform(-0.55, 0.55, 10_000), rng.uniform(-1.1, 1.1, 10_000)])

    fs = ours()
    fs_sampled = ours(defuzz="centroid_sampled", resolution=SKF_OUT_POINTS)
    fa = fs.compile()
    fa_s = fs_sampled.compile()
    out = np.empty(fa.n_out)
    counts = np.zeros(fa.n_in, np.int64)
    ws = np.empty(fa.ws_size)
    ws_s = np.empty(fa_s.ws_size)
    # warm up (compilation / cache load)
    _in_loop(fa, X[:10], out, counts, ws)
    _in_loop(fa_s, X[:10], out, counts, ws_s)
    ev = fs.evaluator()
    ev.evaluate(error=0.0, d_error=0.0)
    fs.evaluate_batch(X[:10])

    # -- scikit-fuzzy -------------------------------------------------------------------------
    sim = skfuzzy_sim()
    n_skf = 150
    ref = np.empty((n_skf, 4))

    def skf_call(k):
        sim.input["error"] = X[k, 0]
        sim.input["d_error"] = X[k, 1]
        sim.compute()
        ref[k] = [sim.output[o] for o in OUTPUTS]

    sim1 = skfuzzy_sim(OUTPUTS[:1])

    def skf1_call(k):
        sim1.input["error"] = X[k, 0]
        sim1.input["d_error"] = X[k, 1]
        sim1.compute()

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for s_ in (sim, sim1):
            s_.input["error"] = 0.123
            s_.input["d_error"] = -0.321
            s_.compute()  # warm-up on an input not in the timed set
        t_skf = _per_call(skf_call, n_skf, repeats=1)
        t_skf1 = _per_call(skf1_call, n_skf, repeats=1)

    # -- ours ---------------------------------------------------------------------------------
    def timed_loop(fa_, ws_, reps=5):
        best = np.inf
        for _ in range(reps):
            t0 = time.perf_counter()
            _in_loop(fa_, X, out, counts, ws_)
            best = min(best, (time.perf_counter() - t0) / len(X))
        return best

    t_loop = timed_loop(fa, ws)
    t_loop_s = timed_loop(fa_s, ws_s)
    xs = [np.ascontiguousarray(X[k]) for k in range(2000)]
    t_call = _per_call(lambda k: evaluate_compiled(fa, xs[k], out, counts, ws), 2000)
    t_flat = _per_call(lambda k: evaluate_flat(fa.f, fa.i, xs[k], out, counts, ws), 2000)
    t_ev = _per_call(lambda k: ev.evaluate(error=X[k, 0], d_error=X[k, 1]), 2000)
    t_sys = _per_call(lambda k: fs.evaluate(error=X[k, 0], d_error=X[k, 1]), 2000)
    best = np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        fs.evaluate_batch(X)
        best = min(best, (time.perf_counter() - t0) / len(X))
    t_batch = best

    exact = fs.evaluate_batch(X[:n_skf])
    sampled = fs_sampled.evaluate_batch(X[:n_skf])
    diff_exact = float(np.max(np.abs(exact - ref)))
    diff_sampled = float(np.max(np.abs(sampled - ref)))

    rows = [
        ("scikit-fuzzy ControlSystemSimulation.compute", t_skf),
        ("scikit-fuzzy, same 15 rules with the first output only", t_skf1),
        ("mecanum njit, inside an njit loop (exact centroid)", t_loop),
        ("mecanum njit, inside an njit loop (centroid_sampled, 301 pts)", t_loop_s),
        ("mecanum evaluate_compiled called from Python", t_call),
        ("mecanum evaluate_flat called from Python", t_flat),
        ("mecanum FuzzyEvaluator.evaluate(**inputs)", t_ev),
        ("mecanum FuzzySystem.evaluate(**inputs)", t_sys),
        ("mecanum evaluate_batch, per sample of 10,000", t_batch),
    ]
    print(f"15-rule, 2-input, 4-output Mamdani control step ({platform.processor() or 'cpu'})")
    print(f"{'path':66s} {'per call':>12s} {'vs skfuzzy':>11s}")
    for name, t in rows:
        print(f"{name:66s} {t * 1e6:10.2f} us {t_skf / t:10.0f}x")
    print(
        "skfuzzy's per-call cost is dominated by rebuilding its rule graph (networkx) in "
        "compute(); ratios above are against the 4-output system"
    )
    print(
        f"max |exact - skfuzzy| = {diff_exact:.2e} N m; "
        f"max |centroid_sampled - skfuzzy| = {diff_sampled:.2e} N m "
        f"(skfuzzy output grid step {0.6 / (SKF_OUT_POINTS - 1):.3g} N m)"
    )
    res = {
        "system": "15 rules, inputs 5 x 3 terms, 4 outputs x 7 terms (tri/trap), min/max Mamdani",
        "skfuzzy_universe_points": {"inputs": SKF_IN_POINTS, "outputs": SKF_OUT_POINTS},
        "per_call_us": {
            "skfuzzy": t_skf * 1e6,
            "skfuzzy_first_output_only": t_skf1 * 1e6,
            "njit_in_loop_exact": t_loop * 1e6,
            "njit_in_loop_sampled": t_loop_s * 1e6,
            "evaluate_compiled_from_python": t_call * 1e6,
            "evaluate_flat_from_python": t_flat * 1e6,
            "evaluator_evaluate": t_ev * 1e6,
            "system_evaluate": t_sys * 1e6,
            "batch_per_sample_10000": t_batch * 1e6,
        },
        "speedup_vs_skfuzzy": {
            "njit_in_loop_exact": t_skf / t_loop,
            "njit_in_loop_sampled": t_skf / t_loop_s,
            "evaluate_compiled_from_python": t_skf / t_call,
            "evaluator_evaluate": t_skf / t_ev,
            "system_evaluate": t_skf / t_sys,
            "batch_per_sample_10000": t_skf / t_batch,
            "njit_in_loop_exact_vs_skfuzzy_1_output": t_skf1 / t_loop,
            "evaluator_evaluate_vs_skfuzzy_1_output": t_skf1 / t_ev,
        },
        "max_abs_diff_N_m": {"exact_vs_skfuzzy": diff_exact, "sampled_vs_skfuzzy": diff_sampled},
        "design_md_baseline_us": {"skfuzzy": 4800.0, "numba_mamdani": 1.2},
    }
    merge_results("fuzzy", res)
    return res


if __name__ == "__main__":
    main()
