"""Files of a tracking run: trajectory.csv, metrics.json, comparison.csv and the figures."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from .metrics import COMPARISON_KEYS, TrackingResult, comparison_table


def write_tracking_outputs(
    result: TrackingResult,
    out_dir: str | Path,
    others: Sequence[TrackingResult] = (),
    title: str | None = None,
) -> Path:
    """Write a tracking run into ``out_dir`` (staged: nothing is left on failure):
    trajectory.csv, metrics.json (metrics, comparison with ``others``, scenario, software),
    comparison.csv, and the plots path.png ("Fig. 13"), errors.png, memberships.png
    (Figs. 9-11), control_surface.png (Fig. 12), summary.json (:func:`tracking_summary`)."""
    from .. import __version__
    from ..io import atomic_write_json, atomic_write_text, staged_output_dir
    from ..plots import save
    from ..plots import tracking as P

    allres = [result, *others]
    sc = result.scenario
    label = title or (sc.title if sc is not None and sc.title else result.path.kind)
    metrics = dict(result.metrics)
    metrics["comparison"] = {
        r.controller.kind: {k: r.metrics.get(k) for k in COMPARISON_KEYS} for r in allres
    }
    metrics["engine"] = result.engine
    metrics["wall_time_s"] = result.wall_time_s
    metrics["reference_params"] = result.path.params
    metrics["rules"] = result.controller.rule_texts()
    metrics["pid_gains"] = dict(vars(result.controller.pid))
    if sc is not None:
        metrics["scenario"] = sc.model_dump(mode="json")
    metrics["vehicle"] = result.trajectory.vehicle.describe()
    metrics["surface"] = result.trajectory.surface.describe()
    metrics["software"] = {"mecanum": __version__}
    system = result.controller.fuzzy_system()
    with staged_output_dir(out_dir) as stage:
        from ..io import atomic_write_bytes
        from ..tablefile import csv_bytes  # the trajectory writer's format (docs/units.md)

        df = result.to_dataframe()
        atomic_write_bytes(stage / "trajectory.csv", csv_bytes({c: df[c].to_numpy() for c in df}))
        atomic_write_json(stage / "metrics.json", metrics)
        atomic_write_json(stage / "summary.json", tracking_summary(allres))
        atomic_write_text(
            stage / "comparison.csv",
            comparison_table(allres).to_csv(index=False, float_format="%.6g"),
        )
        save(
            P.plot_tracking_path(allres, f"Desired and actual path: {label}"),
            stage / "path.png",
        )
        save(
            P.plot_tracking_errors(allres, f"Tracking errors vs time: {label}"),
            stage / "errors.png",
        )
        if system.kind == "mamdani":  # a Sugeno system's outputs are not fuzzy sets
            save(P.plot_controller_memberships(system), stage / "memberships.png")
        save(P.plot_controller_surfaces(system), stage / "control_surface.png")
    return Path(out_dir)


SUMMARY_KEYS = (
    "valid",
    "stalled",
    "invalid_reason",
    "rms_cross_track_m",
    "rms_cross_track_after_settle_m",
    "max_cross_track_after_settle_m",
    "distance_along_path_m",
    "expected_progress_m",
    "saturated_fraction",
    "saturated_samples",
    "control_updates",
    "input_saturation",
    "warnings",
)


def tracking_summary(results: Sequence[TrackingResult]) -> dict:
    """Per controller: validity (a stalled run is invalid, its errors NaN -> null), the
    headline errors, the path covered against the progress expected, and the saturation
    counts and fractions (the content of ``summary.json``)."""
    return {r.controller.kind: {k: r.metrics.get(k) for k in SUMMARY_KEYS} for r in results}
