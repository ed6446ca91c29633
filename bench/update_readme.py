"""Rewrite the README's performance table from bench/results.json.

Run after the bench scripts (``python bench/run_all.py`` does both). The table sits between
the markers ``<!-- perf:start -->`` and ``<!-- perf:end -->`` in README.md; the scaling
table and its figure (bench/bench_scaling.py) between ``<!-- scaling:start -->`` and
``<!-- scaling:end -->`` (added after the performance table if the markers are missing).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


def _get(d: dict[str, Any], path: str) -> Any:
    for part in path.split("."):
        if not isinstance(d, dict) or part not in d:
            return None
        d = d[part]
    return d


def _fmt(x: Any, spec: str) -> str:
    return "n/a" if x is None else format(x, spec)


def table(r: dict[str, Any]) -> str:
    """The markdown table from a results dict."""
    core = r.get("core", {})
    k = _get(core, "single_20s_dt1ms.kernel_sim_s_per_wall_s")
    sim = _get(core, "single_20s_dt1ms.simulate_sim_s_per_wall_s")
    rk45 = _get(core, "scipy_solve_ivp_20s.RK45_default_tol.sim_s_per_wall_s")
    dop = _get(core, "scipy_solve_ivp_20s.DOP853_rtol1e-11_atol1e-12.sim_s_per_wall_s")
    batch = _get(core, "batch_10000.kernel_vehicle_steps_per_s")
    batch_api = _get(core, "batch_10000.simulate_batch_vehicle_steps_per_s")
    prep = _get(core, "batch_10000.prepare_wall_s")
    prep_one = _get(core, "batch_10000.prepare_one_by_one_wall_s")
    comp = _get(core, "compile.compile_s")
    fz = _get(r, "fuzzy.per_call_us.njit_in_loop_exact")
    fz_py = _get(r, "fuzzy.per_call_us.evaluator_evaluate")
    sk = _get(r, "fuzzy.per_call_us.skfuzzy")
    tr = _get(r, "tracking.timings.compiled_loop_fuzzy_ms")
    tr_sim = _get(r, "tracking.timings.simulate_callable_fuzzy_ms")
    fit = _get(r, "identify.model_fit_15_trials_s")
    fit_ivp = _get(r, "identify.coastdown_trial_solve_ivp_s (baseline)")
    fit_cf = _get(r, "identify.coastdown_trial_closed_form_s")
    rep_cold = _get(r, "reproduce.full_cold_s")
    rep_warm = _get(r, "reproduce.full_warm_s")
    quick_cold = _get(r, "reproduce.quick_cold_s")
    quick_warm = _get(r, "reproduce.quick_warm_s")
    study_b = _get(r, "study.batch_kernel_s")
    study_loop = _get(r, "study.baseline_simulate_loop_s")
    cli = _get(r, "cli.command_s")
    cli_base = _get(r, "cli.baseline_pandas_csv_and_plots_s")
    cli_plots = _get(r, "cli.command_with_plots_s")
    slip_k = _get(r, "slip.kernel_sim_s_per_wall_s")
    slip_sim = _get(r, "slip.simulate_sim_s_per_wall_s")
    slip_radau = _get(r, "slip.scipy.Radau.sim_s_per_wall_s")
    slip_batch = _get(r, "slip.simulate_batch_vehicle_steps_per_s")
    drv = _get(r, "drive.ratio_to_torque") or {}
    drv_base = _get(r, "drive.wall_ms")
    drv_base = drv_base.get("torque (baseline)") if drv_base else None

    def ratio(a: Any, b: Any) -> str:
        if a is None or b is None or b == 0:
            return "n/a"
        q = a / b
        return f"{q:,.0f}x" if q >= 10 else f"{q:.2g}x"  # a slow-down shows as 0.43x, not 0x

    rows = [
        "| what | mecanum | baseline (same run) | ratio | target |",
        "|---|---|---|---|---|",
        f"| one vehicle, 20 s at dt = 1 ms, exact model, compiled kernel | {_fmt(k, ',.0f')} "
        f"simulated s per wall s | scipy solve_ivp RK45 (default tol.): {_fmt(rk45, ',.0f')}; "
        f"DOP853 (1e-11): {_fmt(dop, ',.0f')} | {ratio(k, rk45)} vs RK45 | >= 5,000 |",
        f"| the same through `simulate()` (set-up, integration, Trajectory) | "
        f"{_fmt(sim, ',.0f')} sim-s/s | | {ratio(sim, rk45)} vs RK45 | |",
        f"| batch of 10,000 vehicles, 2 threads, kernel | {_fmt(batch, '.3g')} vehicle-steps/s "
        f"| | | >= 4e7 |",
        f"| `simulate_batch` of 10,000 distinct vehicles, 2 s, end to end (set-up "
        f"{_fmt(prep, '.2f')} s) | {_fmt(batch_api, '.3g')} vehicle-steps/s | the set-up "
        f"one vehicle at a time: {_fmt(prep_one, '.2f')} s | {ratio(prep_one, prep)} | >= 2e7 |",
        f"| first-call compile of the kernel (empty cache) | {_fmt(comp, '.1f')} s | | | |",
        f"| model `slip`, one vehicle, 20 s at dt = 1 ms: kernel; `simulate()` | "
        f"{_fmt(slip_k, ',.0f')}; {_fmt(slip_sim, ',.0f')} sim-s/s | scipy Radau (rtol 1e-6) "
        f"on the same right-hand side: {_fmt(slip_radau, ',.1f')} | {ratio(slip_k, slip_radau)}"
        f" | >= 2,000 |",
        f"| model `slip`, `simulate_batch` incl. set-up | {_fmt(slip_batch, '.3g')} "
        f"vehicle-steps/s | | | |",
        f"| drive trains, 5 s, compiled loop: torque + motor; wheel_velocity; twist | "
        f"{_fmt(drv.get('torque + motor'), '.2f')}x; "
        f"{_fmt(drv.get('wheel_velocity + motor'), '.2f')}x; "
        f"{_fmt(drv.get('twist + motor'), '.2f')}x the plain run | plain torque `simulate()`: "
        f"{_fmt(drv_base, '.2f')} ms; twist as a Python callable: "
        f"{_fmt(drv.get('twist, Python callable'), '.0f')}x | | <= 1.2x |",
        f"| roller-angle batch (56 vehicles x 25,000 steps) | {_fmt(study_b, '.2f')} s | loop of "
        f"`simulate()`: {_fmt(study_loop, '.2f')} s | {ratio(study_loop, study_b)} | |",
        f"| fuzzy control step, 15 rules, 4 outputs (compiled, in loop) | {_fmt(fz, '.2f')} us; "
        f"Python API {_fmt(fz_py, '.1f')} us | scikit-fuzzy: {_fmt(sk and sk / 1e3, '.1f')} ms "
        f"| {ratio(sk, fz)} | >= 1,000x |",
        f"| 20 s closed-loop sinusoid (Fig. 13), compiled loop | {_fmt(tr, '.1f')} ms | via "
        f"`simulate()` callable: {_fmt(tr_sim, '.1f')} ms | {ratio(tr_sim, tr)} | <= 50 ms |",
        f"| coast-down trial (1-D exact model, closed form) | "
        f"{_fmt(fit_cf and fit_cf * 1e3, '.2f')}"
        f" ms | solve_ivp: {_fmt(fit_ivp and fit_ivp * 1e3, '.2f')} ms | {ratio(fit_ivp, fit_cf)}"
        f" | |",
        f"| model-based coast-down fit, 15 trials | {_fmt(fit and fit * 1e3, '.0f')} ms | | | |",
        f"| `mecanum simulate examples/longitudinal.toml` (25,001 rows), whole command, warm | "
        f"{_fmt(cli, '.2f')} s; with `--plots` {_fmt(cli_plots, '.2f')} s | pandas `to_csv` "
        f"and the plots, as before: {_fmt(cli_base, '.2f')} s | {ratio(cli_base, cli)} | "
        f"<= 1.5 s |",
        f"| `mecanum reproduce`, full, cold (JIT compile included) | {_fmt(rep_cold, '.1f')} s; "
        f"warm {_fmt(rep_warm, '.1f')} s | | | < 60 s |",
        f"| `mecanum reproduce --quick`, cold; warm | {_fmt(quick_cold, '.1f')} s; "
        f"{_fmt(quick_warm, '.1f')} s | the full run, same benchmark | "
        f"{_fmt(quick_cold and rep_cold and quick_cold / rep_cold, '.2f')}; "
        f"{_fmt(quick_warm and rep_warm and quick_warm / rep_warm, '.2f')} of it | <= 1/3 |",
    ]
    return "\n".join(rows)


def _si(x: float) -> str:
    for unit, f in (("G", 1e9), ("M", 1e6), ("k", 1e3)):
        if abs(x) >= f:
            return f"{x / f:.3g} {unit}"
    return f"{x:.3g} "


def scaling_table(r: dict[str, Any]) -> str:
    """The scaling section (markdown table and figure link) from results["scaling"], or ""."""
    sc = r.get("scaling")
    if not sc:
        return ""
    rows = [
        "How `simulate_batch` grows (exact model, dt = 1 ms; `bench/bench_scaling.py`, "
        f"{sc.get('cpu_count', '?')} cores):",
        "",
        "| vehicles | simulated s | record_every | wall time | vehicle-steps/s | peak memory "
        "| bytes per recorded value |",
        "|---|---|---|---|---|---|---|",
    ]
    for key in ("vehicles", "duration", "record_every"):
        for x in sc.get(key, {}).get("runs", []):
            rows.append(
                f"| {x['vehicles']:,} | {x['duration_s']:g} | {x['record_every']} | "
                f"{x['wall_s']:.3g} s | {x['vehicle_steps_per_s']:.3g} | "
                f"{_si(x['peak_traced_bytes'])}B | {x['bytes_per_recorded_value']:.2f} |"
            )
    if sc.get("marginal_bytes_per_recorded_value") is not None:
        rows += [
            "",
            "Recording costs "
            f"{sc['marginal_bytes_per_recorded_value']:.2f} bytes per recorded value (the slope "
            "of the peak over the duration series: the 8-byte state value and the stuck flag, "
            "no copy); short runs of many vehicles are dominated by the per-vehicle set-up.",
        ]
    if sc.get("plot"):
        rows += ["", f"![wall time and peak memory, log-log]({sc['plot']})"]
    return "\n".join(rows)


def _replace(text: str, start: str, end: str, body: str, after: str | None = None) -> str:
    if start not in text:
        if after is None or after not in text:
            return text
        i = text.index(after) + len(after)
        return text[:i] + "\n\n" + start + "\n" + body + "\n" + end + text[i:]
    a, b = text.index(start) + len(start), text.index(end)
    return text[:a] + "\n" + body + "\n" + text[b:]


def main() -> None:
    results = json.loads((ROOT / "bench" / "results.json").read_text())
    readme = ROOT / "README.md"
    text = readme.read_text()
    text = _replace(text, "<!-- perf:start -->", "<!-- perf:end -->", table(results))
    scaling = scaling_table(results)
    if scaling:
        text = _replace(
            text, "<!-- scaling:start -->", "<!-- scaling:end -->", scaling, "<!-- perf:end -->"
        )
    readme.write_text(text)
    print(table(results))
    print(scaling)


if __name__ == "__main__":
    main()
