"""Outputs of an identification: coefficients table, surface library, comparison, text."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from ..surface import SURFACE_FIELDS, SURFACE_PRESETS, Surface
from .result import Estimate

#: Columns of ``coefficients.csv`` (the first nine are the documented interface).
COEFFICIENT_COLUMNS = [
    "surface",
    "method",
    "direction",
    "coefficient",
    "estimate",
    "std_error",
    "ci_low",
    "ci_high",
    "n",
    "dof",
    "std_error_stat",
    "std_error_resolution",
    "note",
]

#: Which estimate feeds each surface field, best first (our choice: the model-based
#: coast-down fit over the mean-speed energy method; the direct tensile pull over the tilt
#: method, which loads the wheels unevenly; breakaway F0 when no coast-down was run).
SOURCES: dict[str, list[tuple[str, str, str]]] = {
    "rolling_K_s_per_m": [
        ("coastdown-model", "", "rolling_K_s_per_m"),
        ("coastdown-energy", "", "rolling_K_s_per_m"),
    ],
    "rolling_F0": [
        ("coastdown-model", "", "rolling_F0"),
        ("breakaway", "", "rolling_F0"),
        ("coastdown-energy", "", "rolling_F0"),
    ],
    "adhesion_longitudinal": [
        ("tensile", "longitudinal", "adhesion"),
        ("tilt", "longitudinal", "adhesion"),
    ],
    "adhesion_lateral": [
        ("tensile", "lateral", "adhesion"),
        ("tilt", "lateral", "adhesion"),
    ],
}


def results_table(estimates: Sequence[Estimate]) -> pd.DataFrame:
    """All estimates as the ``coefficients.csv`` table (one row per coefficient)."""
    return pd.DataFrame([e.row() for e in estimates], columns=COEFFICIENT_COLUMNS)


def _fmt(x: float) -> str:
    return "nan" if not math.isfinite(x) else f"{x:.4g}"


def _valid(field: str, x: float) -> bool:
    if not math.isfinite(x):
        return False
    return x > 0 if field.startswith("adhesion") else x >= 0


def surface_library(
    estimates: Sequence[Estimate], presets: dict[str, Surface] | None = None
) -> tuple[dict[str, Surface], list[str]]:
    """Surfaces from the estimates (:data:`SOURCES` picks the estimate of each field).

    A field that was not measured (or whose estimate is not physical, e.g. K < 0) is taken
    from the preset of the same name and the provenance says so; a surface without a preset
    that misses a field is left out, with a note. Returns (library, notes).
    """
    presets = SURFACE_PRESETS if presets is None else presets
    by_key = {(e.surface, e.method, e.direction, e.coefficient): e for e in estimates}
    names = list(dict.fromkeys(e.surface for e in estimates))
    lib: dict[str, Surface] = {}
    notes: list[str] = []
    for name in names:
        vals: dict[str, float] = {}
        prov: dict[str, str] = {}
        missing = []
        for fld in SURFACE_FIELDS:
            for method, direction, coef in SOURCES[fld]:
                e = by_key.get((name, method, direction, coef))
                if e is not None and _valid(fld, e.estimate):
                    vals[fld] = e.estimate
                    ci = (
                        f", 95 % CI [{_fmt(e.ci_low)}, {_fmt(e.ci_high)}]"
                        if e.has_ci
                        else ", no CI"
                    )
                    prov[fld] = f"{method} (n={e.n}{ci})"
                    break
            else:
                if name in presets:
                    vals[fld] = getattr(presets[name], fld)
                    prov[fld] = f"not measured: preset '{name}' value"
                else:
                    missing.append(fld)
        if missing:
            notes.append(
                f"surface {name} left out of surfaces.toml: {', '.join(missing)} not measured"
                " and no preset of that name"
            )
            continue
        lib[name] = Surface(name=name, provenance=prov, **vals)
    return lib, notes


def surfaces_toml(library: dict[str, Surface], notes: Sequence[str] = ()) -> str:
    """TOML text that :func:`mecanum.surface.load_surface_library` reads."""
    lines = ["# Surface library written by `mecanum identify`."]
    lines += [f"# note: {n}" for n in notes]
    for name, s in library.items():
        lines.append("")
        lines.append(f"[surfaces.{name}]")
        for fld in SURFACE_FIELDS:
            lines.append(f"{fld} = {float(getattr(s, fld))!r}")
        prov = "; ".join(f"{k}: {v}" for k, v in s.provenance.items())
        prov = prov.replace("\\", "\\\\").replace('"', '\\"')
        lines.append(f'provenance = "{prov}"')
    return "\n".join(lines) + "\n"


def coastdown_comparison(
    estimates: Sequence[Estimate], truth: dict[str, dict[str, float]] | None = None
) -> pd.DataFrame:
    """Energy method(s) against the model-based fit, per surface and coefficient.

    Columns: surface, coefficient, method, estimate, model_fit, minus_model, relative
    (to the model fit), expected_bias (on noise-free trials of the same design, see
    :func:`.methods.energy_method_bias`) and, with ``truth`` ({surface: {coefficient:
    value}}), true and minus_true.
    """
    model = {
        (e.surface, e.coefficient): e.estimate for e in estimates if e.method == "coastdown-model"
    }
    rows = []
    for e in estimates:
        if not e.method.startswith("coastdown-energy"):
            continue
        m = model.get((e.surface, e.coefficient), math.nan)
        row = {
            "surface": e.surface,
            "coefficient": e.coefficient,
            "method": e.method,
            "estimate": e.estimate,
            "model_fit": m,
            "minus_model": e.estimate - m,
            "relative": (e.estimate - m) / m if m else math.nan,
            "expected_bias": e.extra.get("expected_bias", math.nan),
        }
        if truth is not None:
            tv = truth.get(e.surface, {}).get(e.coefficient, math.nan)
            row["true"] = tv
            row["minus_true"] = e.estimate - tv
        rows.append(row)
    return pd.DataFrame(rows)


def rich_table(estimates: Sequence[Estimate], title: str = "Identified coefficients"):
    """A :class:`rich.table.Table` of the estimates for the terminal (notes as numbered
    footnotes in the caption)."""
    from rich.table import Table

    t = Table(title=title)
    for c, just in (
        ("surface", "left"),
        ("method", "left"),
        ("direction", "left"),
        ("coefficient", "left"),
        ("estimate", "right"),
        ("std. error", "right"),
        ("95 % CI", "right"),
        ("n", "right"),
        ("note", "right"),
    ):
        t.add_column(c, justify=just, no_wrap=(c != "note"))  # type: ignore[arg-type]
    notes: list[str] = []
    for e in estimates:
        ci = f"[{_fmt(e.ci_low)}, {_fmt(e.ci_high)}]" if e.has_ci else "-"
        ref = ""
        if e.note:
            if e.note not in notes:
                notes.append(e.note)
            ref = str(notes.index(e.note) + 1)
        t.add_row(
            e.surface,
            e.method,
            e.direction or "-",
            e.coefficient,
            _fmt(e.estimate),
            _fmt(e.std_error),
            ci,
            str(e.n),
            ref,
        )
    if notes:
        t.caption = "\n".join(f"{i + 1}: {n}" for i, n in enumerate(notes))
        t.caption_justify = "left"
    return t


def write_outputs(
    estimates: Sequence[Estimate],
    out: str | Path,
    trials: pd.DataFrame | None = None,
    presets: dict[str, Surface] | None = None,
    plots: bool = True,
    vehicle=None,
) -> dict[str, Path]:
    """Write DIR/coefficients.csv, DIR/surfaces.toml, DIR/coastdown_comparison.csv (if
    coast-down trials were fitted) and the PNG figures (``vehicle``: the one the fits used,
    default paper Table 1), staged so that a failure leaves ``out`` untouched
    (:func:`mecanum.io.staged_output_dir`). Returns name -> final path.
    """
    from ..io import atomic_write_text, staged_output_dir

    out = Path(out)
    lib, notes = surface_library(estimates, presets)
    written: dict[str, str] = {}
    with staged_output_dir(out) as stage:
        table = results_table(estimates)
        atomic_write_text(
            stage / "coefficients.csv", table.to_csv(index=False, float_format="%.6g")
        )
        written["coefficients"] = "coefficients.csv"
        atomic_write_text(stage / "surfaces.toml", surfaces_toml(lib, notes))
        written["surfaces"] = "surfaces.toml"
        comp = coastdown_comparison(estimates)
        if len(comp):
            atomic_write_text(
                stage / "coastdown_comparison.csv", comp.to_csv(index=False, float_format="%.6g")
            )
            written["coastdown_comparison"] = "coastdown_comparison.csv"
        if plots:
            from ..plots import save
            from ..plots.identify import plot_adhesion_and_breakaway, plot_coastdown_fit

            fig = plot_adhesion_and_breakaway(estimates)
            if fig is not None:
                save(fig, stage / "adhesion_trials.png")
                written["adhesion_plot"] = "adhesion_trials.png"
            if trials is not None:
                fig = plot_coastdown_fit(estimates, trials, vehicle)
                if fig is not None:
                    save(fig, stage / "coastdown_fit.png")
                    written["coastdown_plot"] = "coastdown_fit.png"
    return {k: out / v for k, v in written.items()}
