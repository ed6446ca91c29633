"""`mecanum simulate`: one scenario file -> trajectory, summary and plots."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Optional

import typer

from .options import (
    OUT_HELP,
    VEHICLE_HELP,
    check_choice,
    choices,
    inherited_vehicle_note,
    model_names,
    output_dir,
    vehicle_table,
)

METHODS = ("rk4", "reference")


def run_simulate(
    scenario_path: Path,
    out: Path | str,
    model: str | None = None,
    surfaces: Path | None = None,
    method: str = "rk4",
    parquet: bool = False,
    quiet: bool = False,
    vehicle_spec: str | None = None,
) -> dict:
    """Run one scenario and write DIR/trajectory.csv, summary.json and PNG plots.

    Validates everything (including ``out``) before computing; output is staged and
    replaces ``out`` as a whole only when complete. A run that diverges (a state that stops
    being finite) is an error naming the first such time. Returns the summary dict.
    """
    import warnings

    import numpy as np

    from .. import __version__
    from ..config import load_scenario
    from ..io import atomic_write_json, staged_output_dir
    from ..limits import require_finite_run
    from ..plots import save
    from ..plots.core import plot_path, plot_speeds, plot_wheels
    from ..simulate import simulate
    from ..surface import load_surface_library

    check_choice("--model", model, model_names())
    check_choice("--method", method, METHODS)
    out = output_dir(str(out))
    scenario_path = Path(scenario_path)
    sc = load_scenario(scenario_path)
    if model is not None:
        sc = sc.model_copy(update={"model": model})
    if vehicle_spec is not None:  # --vehicle replaces the scenario's [vehicle] table
        sc = sc.model_copy(update={"vehicle": vehicle_table(vehicle_spec)})
    library = load_surface_library(surfaces) if surfaces else None
    vehicle = sc.build_vehicle()
    surface = sc.build_surface(library)
    drive_cmd = _drive_command(sc, method)  # drive train: [drive] mode and [motor]
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        # a diverging run overflows; it is reported below as one line, not as warnings
        warnings.simplefilter("ignore", RuntimeWarning)
        run = simulate if drive_cmd is None else _drive_runner(drive_cmd)
        traj = run(
            vehicle,
            surface,
            sc.build_drive() if drive_cmd is None else drive_cmd,
            sc.duration_s,
            sc.dt_s,
            model=sc.model,
            initial=sc.initial_state(),
            **({"method": method} if drive_cmd is None else {}),
            record_every=sc.record_every,
            check_validity=False,  # said below, as one line each
            **sc.model_options(),
        )
        require_finite_run(
            traj.t, np.concatenate([traj.pose, traj.twist], axis=1), scenario_path.name
        )
    summary = traj.summary()
    summary["scenario"] = str(scenario_path.name)
    summary["title"] = sc.title
    summary["vehicle"] = vehicle.describe()
    summary["surface"] = surface.describe()
    summary["provenance"] = {"vehicle": vehicle.provenance, "surface": surface.provenance}
    summary["software"] = {"mecanum": __version__}
    from ..vehicle import inherited_keys

    summary["vehicle_inherited_keys"] = inherited_keys(vehicle)
    drive_record = traj.meta.get("drive")
    if drive_record is not None:
        summary["drive"] = drive_record.summary()
    with staged_output_dir(out, command="simulate") as stage:
        traj.to_csv(stage / "trajectory.csv")
        if parquet:
            traj.to_parquet(stage / "trajectory.parquet")
        atomic_write_json(stage / "summary.json", summary)
        if drive_record is not None:
            _write_drive_csv(stage / "drive.csv", drive_record)
        label = sc.title or scenario_path.stem
        save(
            plot_speeds(traj, f"Fig. 5 - speeds vs time: {label} ({sc.model} model)"),
            stage / "speeds.png",
        )
        save(plot_path(traj, f"Path in the plane: {label} ({sc.model} model)"), stage / "path.png")
        save(plot_wheels(traj), stage / "wheels.png")
    if not quiet:
        _print_summary(summary, out)
    from rich.console import Console

    from ..validity import messages

    note = inherited_vehicle_note(vehicle)
    if note and not quiet:
        Console(stderr=True).print(f"note: {note}", highlight=False, markup=False, soft_wrap=True)
    for _, text in messages(summary):
        Console(stderr=True).print(f"warning: {text}", highlight=False, soft_wrap=True)
    return summary


def _drive_command(sc, method: str):
    """The scenario's drive train (None: plain torques, the plain kernel); the compiled
    drive loop is a fixed-step run, so ``--method reference`` is refused with it."""
    from ..errors import UserInputError

    cmd = sc.build_drive_command()
    if cmd is not None and method != "rk4":
        raise UserInputError(
            "--method", method, "rk4 with a drive train ([drive] mode or [motor] given)"
        )
    return cmd


def _drive_runner(cmd):
    """simulate()'s call shape for a drive-train run (:func:`mecanum.simulate_drive`)."""
    from ..drive_sim import simulate_drive

    def run(vehicle, surface, _cmd, duration_s, dt_s, **kw):
        return simulate_drive(vehicle, surface, cmd, duration_s, dt_s, **kw)

    return run


def _write_drive_csv(path: Path, record) -> None:
    """drive.csv: commanded vs actual wheel speeds, clips, current, power, energy, SOC."""
    import pandas as pd

    from ..io import atomic_write_text

    atomic_write_text(path, pd.DataFrame(record.to_columns()).to_csv(index=False))


def _print_summary(summary: dict, out: Path) -> None:
    from rich.console import Console
    from rich.table import Table

    def fmt(v: object) -> str:
        if v is None:
            return "-"
        if isinstance(v, float):
            return f"{v:.6g}"
        if isinstance(v, dict):
            return json.dumps({k: round(x, 6) if isinstance(x, float) else x for k, x in v.items()})
        return str(v)

    table = Table(title=f"mecanum simulate: {summary['scenario']} ({summary['model']} model)")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    for key in (
        "steady_speed_m_s",
        "time_to_two_thirds_steady_s",
        "steady_yaw_rate_rad_s",
        "distance_m",
        "final_pose",
        "motor_energy_J",
        "resistance_energy_J",
        "kinetic_energy_change_J",
        "max_adhesion_use",
        "slip_predicted",
    ):
        table.add_row(key, fmt(summary.get(key)))
    Console().print(table)
    Console().print(f"wrote {out}/trajectory.csv, summary.json, speeds.png, path.png, wheels.png")
    for note in (summary.get("drive") or {}).get("notes", []):
        Console().print(f"note: {note}", highlight=False, markup=False, soft_wrap=True)


def register(app: typer.Typer) -> None:
    """Add the ``simulate`` command to ``app``."""

    @app.command("simulate", short_help="Simulate one scenario file (trajectory, summary, plots).")
    def simulate_cmd(
        scenario: Annotated[Path, typer.Argument(help="Scenario TOML file (see examples/).")],
        out: Annotated[str, typer.Option("--out", "-o", metavar="DIR", help=OUT_HELP)],
        model: Annotated[
            Optional[str],  # noqa: UP045 - typer needs Optional here
            typer.Option(
                metavar=choices(model_names()),
                help="Override the scenario's model (default: the scenario's, else exact).",
            ),
        ] = None,
        surfaces: Annotated[
            Optional[Path],  # noqa: UP045
            typer.Option(help="Surface library TOML (as written by `mecanum identify`)."),
        ] = None,
        method: Annotated[
            str,
            typer.Option(
                metavar=choices(METHODS),
                help="rk4 (compiled, fixed step) or reference (solve_ivp, slow).",
            ),
        ] = "rk4",
        parquet: Annotated[bool, typer.Option(help="Also write trajectory.parquet.")] = False,
        vehicle: Annotated[
            Optional[str],  # noqa: UP045
            typer.Option("--vehicle", metavar="PRESET|FILE.toml", help=VEHICLE_HELP),
        ] = None,
    ) -> None:
        """Simulate one scenario: writes OUT/trajectory.csv (t, X, Y, psi, vx, vy, omega,
        phi_dot_1..4, M_1..4, resistance, contact forces; SI units), OUT/summary.json
        (steady speed, time to 2/3 of it, distance, final pose, motor and resistance
        energy) and the plots speeds.png (as the paper's Fig. 5), path.png, wheels.png."""
        run_simulate(scenario, out, model, surfaces, method, parquet, vehicle_spec=vehicle)
