"""`mecanum track`: closed-loop trajectory tracking of one scenario file (paper section 4)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..errors import UserInputError
from .options import OUT_HELP, VEHICLE_HELP, check_choice, choices, output_dir

#: Controller kinds and engines (as in mecanum.tracking, which is slow to import for --help).
CONTROLLERS = ("fuzzy", "pid")
ENGINES = ("compiled", "simulate")


def path_samples(sc, base_dir: Path) -> float:
    """Number of samples of the scenario's reference-path table (before building it), so
    that a 1e9 m path or a 0.1 mm wavelength is refused instead of allocated."""
    import math

    from ..control import trajectories as tr

    r = sc.reference
    h = r.spacing_m or tr.DEFAULT_SPACING_M
    if r.type == "sinusoid":
        a = 0.5 if r.amplitude_m is None else r.amplitude_m
        k = 2 * math.pi / (r.wavelength_m or 5.0)
        return (r.length_m or 40.0) * math.sqrt(1 + (a * k) ** 2) / h
    if r.type == "line":
        return (r.length_m or 40.0) / h
    if r.type == "circle":
        return 2 * math.pi * (r.radius_m or 2.0) / h
    if r.type == "figure_eight":
        return 4 * ((r.half_width_m or 3.0) + (r.half_height_m or 1.5)) / h
    path = Path(r.file)
    pts = tr.read_waypoints_csv(path if path.is_absolute() else base_dir / path)
    if pts.shape[0] < 2:
        return 0.0
    import numpy as np

    return 1.2 * float(np.sum(np.hypot(*np.diff(pts, axis=0).T))) / h + pts.shape[0]


def check_track_size(scenario_path: Path) -> None:
    """Validate the scenario's schema and refuse a run or a path too large for memory."""
    from ..config import load_scenario
    from ..limits import BYTES_PER_PATH_SAMPLE, check_memory
    from ..tracking import TrackingScenario

    sc = load_scenario(scenario_path, TrackingScenario)
    n = path_samples(sc, scenario_path.parent)
    try:
        check_memory(
            n * BYTES_PER_PATH_SAMPLE,
            "reference",
            sc.reference.type,
            f"{n:,.0f} path samples",
            "a shorter path, a longer wavelength or a larger spacing_m",
        )
    except UserInputError as e:
        raise UserInputError(e.field, e.value, e.allowed, where=scenario_path.name) from None


def run_track(
    scenario_path: Path | str,
    out: Path | str,
    controller: str | None = None,
    engine: str = "compiled",
    compare: bool = True,
    quiet: bool = False,
    controller_file: Path | str | None = None,
    vehicle_spec: str | None = None,
) -> dict:
    """Run a tracking scenario and write its outputs (see :func:`register`). Everything is
    validated (the output folder and the run's size included) and simulated before anything
    is written; a diverging run is an error. Returns the metrics dict."""
    import warnings

    import numpy as np

    from ..limits import require_finite_run
    from ..tracking import load_tracking_scenario, run_tracking, write_tracking_outputs

    check_choice("--controller", controller, CONTROLLERS)
    check_choice("--engine", engine, ENGINES)
    out = output_dir(str(out))
    scenario_path = Path(scenario_path)
    check_track_size(scenario_path)
    sc = load_tracking_scenario(scenario_path)
    if vehicle_spec is not None:  # --vehicle replaces the scenario's [vehicle] table
        from .options import vehicle_table

        sc = sc.model_copy(update={"vehicle": vehicle_table(vehicle_spec)})
    from .options import inherited_vehicle_note

    note = inherited_vehicle_note(sc.build_vehicle())
    if note and not quiet:
        from rich.console import Console

        Console(stderr=True).print(f"note: {note}", highlight=False, markup=False)
    system = None
    if controller_file is not None and Path(controller_file).suffix.lower() == ".toml":
        sc = sc.with_controller_file(controller_file)  # [controller] keys (mecanum tune)
    elif controller_file is not None:
        from ..control import load_controller_file

        system = load_controller_file(controller_file)  # bad files: file:line:col, exit 2
    kind = controller or sc.controller.kind
    from ..tracking import TrackingWarning

    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        warnings.simplefilter("ignore", TrackingWarning)  # printed below, one line each
        main = run_tracking(sc, kind, engine=engine, fuzzy_system=system)
        others = []
        if compare:
            other = "pid" if kind == "fuzzy" else "fuzzy"
            others.append(run_tracking(sc, other, engine=engine, fuzzy_system=system))
    for r in (main, *others):
        tj = r.trajectory
        require_finite_run(
            tj.t,
            np.concatenate([tj.pose, tj.twist], axis=1),
            f"{scenario_path.name} ({r.controller.kind})",
        )
    write_tracking_outputs(main, out, others, title=sc.title or scenario_path.stem)
    if not quiet:
        _print(main, others, out, scenario_path.name)
    return main.metrics


def _print(main, others, out: Path, name: str) -> None:
    from rich.console import Console
    from rich.table import Table

    from ..tracking import COMPARISON_KEYS

    res = [main, *others]
    table = Table(title=f"mecanum track: {name} ({main.path.kind})")
    table.add_column("metric")
    for r in res:
        table.add_column(r.controller.kind, justify="right")
    for k in COMPARISON_KEYS:
        vals = [r.metrics.get(k) for r in res]
        table.add_row(k, *("-" if v is None else f"{v:.4g}" for v in vals))
    Console().print(table)
    for r in res:
        state = "valid" if r.valid else f"INVALID ({r.metrics.get('invalid_reason')})"
        sat = ", ".join(
            f"{k} clipped {v['count']} of {r.metrics['control_updates']} updates "
            f"({v['fraction']:.0%})"
            for k, v in r.metrics.get("input_saturation", {}).items()
        )
        Console().print(
            f"{r.controller.kind}: {state}; wheels at a torque limit "
            f"{r.metrics['saturated_fraction']:.0%} of the time" + (f"; {sat}" if sat else ""),
            highlight=False,
        )
    _warn(res)
    Console().print(
        f"wrote {out}/trajectory.csv, metrics.json, summary.json, comparison.csv, path.png, "
        "errors.png, "
        "memberships.png, control_surface.png"
    )


def _warn(results) -> None:
    """One stderr line per stall or saturation warning of the runs."""
    for r in results:
        for w in r.warnings:
            typer.echo(f"warning: {r.controller.kind}: {w}", err=True)


def register(app: typer.Typer) -> None:
    """Add the ``track`` command to ``app``."""

    @app.command(
        "track", short_help="Closed-loop path tracking with the paper's fuzzy controller or PID."
    )
    def track_cmd(
        scenario: Annotated[
            Path, typer.Argument(help="Tracking scenario TOML (see examples/track_*.toml).")
        ],
        out: Annotated[str, typer.Option("--out", "-o", metavar="DIR", help=OUT_HELP)],
        controller: Annotated[
            str | None,
            typer.Option(
                metavar=choices(CONTROLLERS),
                help="fuzzy (the paper's controller) or pid (baseline); "
                "default: the kind in the scenario's controller table.",
            ),
        ] = None,
        engine: Annotated[
            str,
            typer.Option(
                metavar=choices(ENGINES),
                help="compiled (whole loop in numba, fast) or simulate (the controller as a "
                "callable drive of mecanum.simulate.simulate).",
            ),
        ] = "compiled",
        compare: Annotated[
            bool, typer.Option(help="Also run the other controller and write the comparison.")
        ] = True,
        controller_file: Annotated[
            Path | None,
            typer.Option(
                "--controller-file",
                metavar="FILE.fis|FILE.toml",
                help="A controller TOML file (a [controller] table, e.g. written by "
                "mecanum tune; its keys replace the scenario's) or a MATLAB .fis rule base "
                "for the fuzzy controller (inputs e [m], de/dt [m/s]; outputs the torque "
                "increments of wheels 1-4 [N m]), evaluated as MATLAB's evalfis does.",
            ),
        ] = None,
        vehicle: Annotated[
            str | None,
            typer.Option("--vehicle", metavar="PRESET|FILE.toml", help=VEHICLE_HELP),
        ] = None,
    ) -> None:
        """Track the scenario's reference path with its controller (exact model by default)
        (paper section 4, Fig. 13).

        Writes OUT/trajectory.csv (the simulate columns plus cross_track_m,
        d_cross_track_m_s, heading_error_rad, arc_length_m, X_ref, Y_ref; SI units),
        OUT/metrics.json (RMS and maximum cross-track error overall and after the settle
        length, for the sinusoid after the first wavelength; heading error, motor energy,
        control effort, the fuzzy-vs-PID comparison, the rules and the scenario),
        OUT/comparison.csv and the plots path.png (the paper's Fig. 13), errors.png,
        memberships.png (Figs. 9-11) and control_surface.png (Fig. 12).

        Unknown keys, bad rules or unknown terms: a one-line error, exit code 2, nothing
        written. See docs/controller.md for the scenario keys."""
        run_track(
            scenario,
            out,
            controller,
            engine,
            compare,
            controller_file=controller_file,
            vehicle_spec=vehicle,
        )
