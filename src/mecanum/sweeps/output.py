"""A sweep's files: the tidy table (Parquet and CSV), ``summary.json``, the figures.

* ``results.parquet``, ``results.csv``: one row per case: ``case``, the varied keys (named
  as in the scenario file, so with their units), the outputs (SI, unit suffixes);
* ``sensitivity.csv`` (``method = "sobol"``): S1, ST and their 95 % half-widths of each
  output that varies, for each varied key;
* ``trajectories.parquet`` (``keep_trajectories``): long format, case, t_s and the state;
* ``summary.json``: the plan, counts, timing, the estimate, statistics of every output and
  the sensitivity indices;
* ``outputs_vs_parameters.png``: each varied output against each varied key (small
  multiples); ``sensitivity.png`` (sobol).
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..io import atomic_write_bytes, atomic_write_json, atomic_write_text
from .compute import FLAGS
from .sensitivity import sobol_indices

#: The outputs drawn and analysed first (when they vary), open loop and tracking.
HEADLINE = (
    "steady_speed_m_s",
    "steady_vx_m_s",
    "steady_vy_m_s",
    "steady_yaw_rate_rad_s",
    "time_to_two_thirds_steady_s",
    "energy_per_metre_J_per_m",
    "max_adhesion_use",
    "rms_cross_track_after_settle_m",
    "max_cross_track_m",
    "rms_heading_error_rad",
    "saturated_fraction",
    "distance_m",
)

#: At most this many outputs in a figure (our choice: readable small multiples).
MAX_FIGURE_OUTPUTS = 6

_UNITS = (
    ("_J_per_m", "J/m"),
    ("_s_per_m", "s/m"),
    ("_rad_s", "rad/s"),
    ("_m_s", "m/s"),
    ("_kgm2", "kg m^2"),
    ("_kg", "kg"),
    ("_deg", "deg"),
    ("_rad", "rad"),
    ("_Nm", "N m"),
    ("_N", "N"),
    ("_J", "J"),
    ("_m", "m"),
    ("_s", "s"),
)


def unit_of(column: str) -> str:
    """The unit a column name's suffix states ("-" for dimensionless)."""
    name = column.split("[")[0]
    for suffix, unit in _UNITS:
        if name.endswith(suffix):
            return unit
    return "-"


def label(column: str) -> str:
    """Axis label: the column and its unit."""
    return f"{column} [{unit_of(column)}]"


def varying_outputs(df: pd.DataFrame, outputs: tuple[str, ...]) -> list[str]:
    """The float outputs that take more than one value over the cases, headline ones first."""
    out = []
    order = [c for c in HEADLINE if c in outputs] + [c for c in outputs if c not in HEADLINE]
    for c in order:
        if c in FLAGS:
            continue
        x = df[c].to_numpy(dtype=float)
        x = x[np.isfinite(x)]
        if x.size > 1 and np.ptp(x) > 1e-12 * max(1.0, float(np.max(np.abs(x)))):
            out.append(c)
    return out


def statistics(df: pd.DataFrame, columns: list[str]) -> dict[str, Any]:
    """Mean, std, min, 5/50/95 % quantiles, max and finite count of each column."""
    out: dict[str, Any] = {}
    for c in columns:
        if c in FLAGS:
            out[c] = {"share_true": float(df[c].mean())}
            continue
        if not pd.api.types.is_numeric_dtype(df[c]):
            out[c] = {"counts": {str(k): int(v) for k, v in df[c].value_counts().items()}}
            continue
        x = df[c].to_numpy(dtype=float)
        x = x[np.isfinite(x)]
        if x.size == 0:
            out[c] = {"n_finite": 0}
            continue
        q05, q50, q95 = np.quantile(x, [0.05, 0.5, 0.95])
        out[c] = {
            "n_finite": int(x.size),
            "mean": float(np.mean(x)),
            "std": float(np.std(x, ddof=1)) if x.size > 1 else 0.0,
            "min": float(np.min(x)),
            "q05": float(q05),
            "q50": float(q50),
            "q95": float(q95),
            "max": float(np.max(x)),
        }
    return out


def sensitivity_table(
    df: pd.DataFrame, params: tuple[str, ...], outputs: list[str], seed: int
) -> pd.DataFrame:
    """S1, ST and their 95 % half-widths, one row per (output, parameter)."""
    rows = []
    d = len(params)
    for c in outputs:
        r = sobol_indices(df[c].to_numpy(dtype=float), d, seed)
        for i, p in enumerate(params):
            rows.append(
                {
                    "output": c,
                    "parameter": p,
                    "S1": r["S1"][i],
                    "S1_conf": r["S1_conf"][i],
                    "ST": r["ST"][i],
                    "ST_conf": r["ST_conf"][i],
                }
            )
    return pd.DataFrame(rows, columns=["output", "parameter", "S1", "S1_conf", "ST", "ST_conf"])


def plot_outputs_vs_parameters(df: pd.DataFrame, params, outputs, fig=None, max_points=20_000):
    """Small multiples: row = output, column = varied key; points coloured by the first
    key that takes names (e.g. the floor), if any. Returns the Figure."""
    import matplotlib.pyplot as plt

    params, outputs = list(params), list(outputs)
    fig = fig or plt.figure(
        figsize=(3.0 * len(params) + 0.8, 2.2 * len(outputs) + 1.0), layout="constrained"
    )
    axes = fig.subplots(len(outputs), len(params), squeeze=False)
    sel = df if len(df) <= max_points else df.sample(max_points, random_state=0)
    named = [p for p in params if not pd.api.types.is_numeric_dtype(df[p])]
    colour_by = named[0] if named else None
    groups = sorted(sel[colour_by].unique()) if colour_by else [None]
    for j, p in enumerate(params):
        numeric = p not in named
        cats = None if numeric else sorted(df[p].unique())
        for i, o in enumerate(outputs):
            ax = axes[i, j]
            for g in groups:
                part = sel if g is None else sel[sel[colour_by] == g]
                x = part[p] if numeric else part[p].map({c: k for k, c in enumerate(cats)})
                lab = "case" if g is None else f"{colour_by} = {g}"
                ax.scatter(x, part[o], s=5, alpha=0.5, linewidths=0, rasterized=True, label=lab)
            if cats is not None:
                ax.set_xticks(range(len(cats)), cats)
                ax.set_xlim(-0.5, len(cats) - 0.5)
            if i == len(outputs) - 1:
                ax.set_xlabel(label(p) if numeric else p)
            if j == 0:
                ax.set_ylabel(f"{o}\n[{unit_of(o)}]", fontsize=8)
            ax.grid(alpha=0.3)
    if colour_by:
        handles, labels = axes[0, 0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncols=len(groups), fontsize=8)
    fig.suptitle(f"Sweep: each output against each varied key ({len(df)} cases)")
    return fig


def plot_sensitivity(table: pd.DataFrame, fig=None):
    """Bars of S1 and ST (with 95 % intervals) per varied key, one panel per output."""
    import matplotlib.pyplot as plt

    outputs = list(dict.fromkeys(table["output"]))[:MAX_FIGURE_OUTPUTS]
    fig = fig or plt.figure(
        figsize=(4.2 * min(3, len(outputs)), 3.2 * -(-len(outputs) // 3) + 0.6),
        layout="constrained",
    )
    axes = fig.subplots(-(-len(outputs) // 3), min(3, len(outputs)), squeeze=False).ravel()
    for ax, o in zip(axes, outputs):
        t = table[table["output"] == o]
        k = np.arange(len(t))
        ax.bar(k - 0.2, t["S1"], 0.4, yerr=t["S1_conf"], label="first order S1", capsize=2)
        ax.bar(k + 0.2, t["ST"], 0.4, yerr=t["ST_conf"], label="total ST", capsize=2)
        ax.set_xticks(k, t["parameter"], rotation=20, ha="right", fontsize=8)
        ax.set_ylabel("Sobol index [-]")
        ax.set_title(o, fontsize=9)
        ax.grid(alpha=0.3, axis="y")
    for ax in axes[len(outputs) :]:
        ax.set_visible(False)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=2, fontsize=8)
    fig.suptitle("Variance-based sensitivity (Saltelli design; S1 Saltelli 2010, ST Jansen)")
    return fig


def write_table(df: pd.DataFrame, stage: Path, name: str) -> dict[str, Path]:
    """``name.parquet`` and ``name.csv`` (17 significant digits: the floats round-trip)."""
    buf = io.BytesIO()
    df.to_parquet(buf, index=False)
    return {
        f"{name}_parquet": atomic_write_bytes(stage / f"{name}.parquet", buf.getvalue()),
        f"{name}_csv": atomic_write_text(
            stage / f"{name}.csv", df.to_csv(index=False, float_format="%.17g")
        ),
    }


def trajectories_frame(t: np.ndarray, states: np.ndarray, cases: np.ndarray) -> pd.DataFrame:
    """Long table of kept trajectories: case, t_s, X_m, Y_m, psi_rad, vx_m_s, vy_m_s,
    omega_rad_s."""
    n, m = states.shape[:2]
    from .. import columns as C

    cols = (*C.POSE, *C.TWIST)
    data: dict[str, np.ndarray] = {"case": np.repeat(cases, m), C.T: np.tile(t, n)}
    for j, c in enumerate(cols):
        data[c] = states[:, :, j].ravel()
    return pd.DataFrame(data)


def write_outputs(
    stage: Path,
    df: pd.DataFrame,
    plan_json: dict[str, Any],
    params: tuple[str, ...],
    outputs: tuple[str, ...],
    method: str,
    seed: int,
    extra_summary: dict[str, Any],
    trajectories: pd.DataFrame | None = None,
    figures: bool = True,
) -> tuple[dict[str, Path], dict[str, Any]]:
    """Write every file of a finished sweep into ``stage`` (the figures only if
    ``figures``); returns (files, summary)."""
    from ..plots import save

    files = write_table(df, stage, "results")
    vary = varying_outputs(df, outputs)
    summary: dict[str, Any] = {
        "plan": plan_json,
        "n_cases": int(len(df)),
        **extra_summary,
        "varied": statistics(df, list(params)),
        "outputs": statistics(df, list(outputs)),
        "outputs_that_vary": vary,
    }
    if method == "sobol" and vary:
        sens = sensitivity_table(df, params, vary, seed)
        files["sensitivity"] = atomic_write_text(
            stage / "sensitivity.csv", sens.to_csv(index=False, float_format="%.6g")
        )
        summary["sensitivity"] = {
            o: {
                r.parameter: {"S1": r.S1, "S1_conf": r.S1_conf, "ST": r.ST, "ST_conf": r.ST_conf}
                for r in sens[sens["output"] == o].itertuples()
            }
            for o in vary
        }
        summary["sensitivity_estimator"] = (
            "Saltelli design on a scrambled Sobol sequence; S1 Saltelli (2010), ST Jansen "
            "(1999); 95 % half-widths from 200 bootstrap resamples"
        )
        if figures:
            files["sensitivity_png"] = save(plot_sensitivity(sens), stage / "sensitivity.png")
    if vary and figures:
        fig = plot_outputs_vs_parameters(df, params, vary[:MAX_FIGURE_OUTPUTS])
        files["figure"] = save(fig, stage / "outputs_vs_parameters.png")
    if trajectories is not None:
        buf = io.BytesIO()
        trajectories.to_parquet(buf, index=False)
        files["trajectories"] = atomic_write_bytes(stage / "trajectories.parquet", buf.getvalue())
    files["summary"] = atomic_write_json(stage / "summary.json", summary)
    return files, summary
