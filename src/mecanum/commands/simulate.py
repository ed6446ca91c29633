"""`mecanum simulate`: one scenario file -> trajectory, summary and plots."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.console import Console

from ..errors import UserInputError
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
    plots: bool = False,
    vehicle_spec: str | None = None,
) -> dict:
    """Run one scenario and write DIR/trajectory.csv, summary.json and (``plots``) PNG
    plots. A run whose recorded samples would exceed the memory limit
    (:mod:`mecanum.limits`) is streamed to disk in chunks (:mod:`mecanum.streaming`; no
    plots then), with a line saying so.

    Validates everything (including ``out``) before computing; output is staged and
    replaces ``out`` as a whole only when complete. A run that diverges (a state that stops
    being finite) is an error naming the first such time. Returns the summary dict.
    """
    import warnings

    import numpy as np

    from .. import __version__
    from ..config import load_scenario
    from ..io import atomic_write_json, staged_output_dir
    from ..limits import check_disk_space, needs_streaming, recorded_rows, require_finite_run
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
    stream = needs_streaming(sc.duration_s, sc.dt_s, sc.record_every)
    rows = recorded_rows(sc.duration_s, sc.dt_s, sc.record_every)
    if stream:
        if drive_cmd is not None:
            raise UserInputError(
                "duration_s",
                sc.duration_s,
                f"a drive-train run whose {rows:,.0f} recorded samples fit the memory limit "
                "(raise record_every or MECANUM_MEMORY_LIMIT)",
            )
        if method != "rk4":
            raise UserInputError("--method", method, "rk4 for a run streamed to disk")
        check_disk_space(rows, out.parent, "duration_s", sc.duration_s)
    traj = None
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        # a diverging run overflows; it is reported below as one line, not as warnings
        warnings.simplefilter("ignore", RuntimeWarning)
        drive = sc.build_drive() if drive_cmd is None else drive_cmd
        run_args = (vehicle, surface, drive, sc.duration_s, sc.dt_s)
        run_kw = dict(
            model=sc.model,
            initial=sc.initial_state(),
            record_every=sc.record_every,
            **sc.model_options(),
        )
        if drive_cmd is not None:
            from ..drive_sim import simulate_drive

            traj = simulate_drive(*run_args, check_validity=False, **run_kw)
        elif not stream:
            traj = simulate(
                *run_args,
                method=method,
                check_validity=False,  # said below, as one line each
                **run_kw,
            )
        if traj is not None:
            require_finite_run(
                traj.t, np.concatenate([traj.pose, traj.twist], axis=1), scenario_path.name
            )
            summary = traj.summary()
    drive_record = traj.meta.get("drive") if traj is not None else None
    with staged_output_dir(out, command="simulate") as stage:
        if traj is not None:
            traj.to_csv(stage / "trajectory.csv")
            if parquet:
                traj.to_parquet(stage / "trajectory.parquet")
        else:
            from ..streaming import stream_run
            from ..tablefile import TableWriter

            Console(stderr=True).print(
                f"streaming to disk: {rows:,.0f} recorded samples would not fit the memory "
                "limit; the run is written in chunks as it is computed",
                highlight=False,
                soft_wrap=True,
            )
            with (
                warnings.catch_warnings(),
                np.errstate(all="ignore"),
                TableWriter(
                    stage / "trajectory.csv", stage / "trajectory.parquet" if parquet else None
                ) as writer,
            ):
                warnings.simplefilter("ignore", RuntimeWarning)
                summary = stream_run(*run_args, writer, where=scenario_path.name, **run_kw).summary
        summary["scenario"] = str(scenario_path.name)
        summary["title"] = sc.title
        summary["vehicle"] = vehicle.describe()
        summary["surface"] = surface.describe()
        summary["provenance"] = {"vehicle": vehicle.provenance, "surface": surface.provenance}
        summary["software"] = {"mecanum": __version__}
        from ..vehicle import inherited_keys

        summary["vehicle_inherited_keys"] = inherited_keys(vehicle)
        if drive_record is not None:
            summary["drive"] = drive_record.summary()
            _write_drive_csv(stage / "drive.csv", drive_record)
        atomic_write_json(stage / "summary.json", summary)
        if plots and traj is not None:
            from ..plots import save
            from ..plots.core import plot_path, plot_speeds, plot_wheels

            label = sc.title or scenario_path.stem
            save(
                plot_speeds(traj, f"Fig. 5 - speeds vs time: {label} ({sc.model} model)"),
                stage / "speeds.png",
            )
            save(
                plot_path(traj, f"Path in the plane: {label} ({sc.model} model)"),
                stage / "path.png",
            )
            save(plot_wheels(traj), stage / "wheels.png")
    if not quiet:
        _print_summary(summary, out, plots and traj is not None, parquet)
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
    cmd = sc.build_drive_command()
    if cmd is not None and method != "rk4":
        raise UserInputError(
            "--method", method, "rk4 with a drive train ([drive] mode or [motor] given)"
        )
    return cmd


def _write_drive_csv(path: Path, record) -> None:
    """drive.csv: commanded vs actual wheel speeds, clips, current, power, energy, SOC
    (the trajectory writer's format, :mod:`mecanum.tablefile`)."""
    from ..io import atomic_write_bytes
    from ..tablefile import csv_bytes

    atomic_write_bytes(path, csv_bytes(record.to_columns()))


def _print_summary(summary: dict, out: Path, plots: bool, parquet: bool) -> None:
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
    for note in (summary.get("drive") or {}).get("notes", []):
        Console().print(f"note: {note}", highlight=False, markup=False, soft_wrap=True)
    files = ["trajectory.csv"] + ["trajectory.parquet"] * parquet + ["summary.json"]
    files += ["speeds.png", "path.png", "wheels.png"] * plots
    files += ["drive.csv"] * ("drive" in summary)
    Console().print(f"wrote {out}/{', '.join(files)}")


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
        plots: Annotated[
            bool, typer.Option("--plots", help="Also draw speeds.png, path.png, wheels.png.")
        ] = False,
        vehicle: Annotated[
            Optional[str],  # noqa: UP045
            typer.Option("--vehicle", metavar="PRESET|FILE.toml", help=VEHICLE_HELP),
        ] = None,
    ) -> None:
        """Simulate one scenario: writes OUT/trajectory.csv (t_s, X_m, Y_m, psi_rad, vx_m_s,
        vy_m_s, omega_rad_s, phi_dot_i_rad_s, M_i_Nm, resistance, contact forces; each
        column's SI unit in its name, docs/units.md), OUT/summary.json (steady speed, time
        to 2/3 of it, distance, final pose, motor and resistance energy) and, with --plots,
        speeds.png (as the paper's Fig. 5), path.png, wheels.png. A run too long for the
        memory limit is streamed to disk."""
        run_simulate(
            scenario, out, model, surfaces, method, parquet, plots=plots, vehicle_spec=vehicle
        )
