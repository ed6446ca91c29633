"""`mecanum size`: a duty cycle -> torques, speeds, power and whether motor and grip suffice."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from .options import VEHICLE_HELP


def run_size(
    scenario_path: Path, out: Path, quiet: bool = False, vehicle_spec: str | None = None
) -> dict:
    """Size the drive train for the scenario's duty cycle; writes OUT/sizing.json,
    OUT/duty.csv (every duty sample, unit suffixes) and OUT/torque_speed.png. Everything is
    validated before anything is written; output is staged and moved into ``out`` whole."""
    from .. import __version__
    from ..io import atomic_write_json, staged_output_dir
    from ..plots import save
    from ..plots.sizing import plot_torque_speed
    from ..sizing import size_motor
    from ..sizing_scenario import load_sizing_scenario
    from ..vehicle import inherited_keys
    from .options import inherited_vehicle_note

    sc = load_sizing_scenario(scenario_path)
    if vehicle_spec is not None:  # --vehicle replaces the scenario's [vehicle] table
        from .options import vehicle_table

        sc = sc.model_copy(update={"vehicle": vehicle_table(vehicle_spec)})
    vehicle = sc.build_vehicle()
    surface = sc.build_surface()
    motor = sc.motor.build() if sc.motor is not None else None
    path = sc.build_reference()
    d = sc.duty
    res = size_motor(
        vehicle,
        surface,
        path,
        speed_m_s=d.speed_m_s,
        accel_m_s2=d.accel_m_s2,
        heading=d.heading,
        payload_kg=d.payload_kg,
        motor=motor,
        dt_s=d.dt_s,
    )
    summary = res.summary()
    summary |= {
        "scenario": scenario_path.name,
        "title": sc.title,
        "vehicle": vehicle.describe(),
        "vehicle_inherited_keys": inherited_keys(vehicle),
        "surface": surface.describe(),
        "motor": motor.describe() if motor is not None else None,
        "duty": d.model_dump(),
        "path": {"type": path.kind, **{k: v for k, v in path.params.items() if k != "points_m"}},
        "software": {"mecanum": __version__},
    }
    with staged_output_dir(out) as stage:
        atomic_write_json(stage / "sizing.json", summary)
        res.inverse.to_dataframe().to_csv(stage / "duty.csv", index=False, float_format="%.9g")
        save(plot_torque_speed(res).figure, stage / "torque_speed.png")
    if not quiet:
        _print(summary, out)
        note = inherited_vehicle_note(vehicle)
        if note:
            from rich.console import Console

            Console(stderr=True).print(f"note: {note}", highlight=False, markup=False)
    return summary


def _print(summary: dict, out: Path) -> None:
    from rich.console import Console
    from rich.table import Table

    def wheels(v: list[float] | None) -> list[str]:
        return ["-"] * 4 if v is None else [f"{x:.4g}" for x in v]

    table = Table(title=f"mecanum size: {summary['scenario']} ({summary['distance_m']:.4g} m)")
    table.add_column("per wheel")
    for name in ("1 FL", "2 FR", "3 RL", "4 RR"):
        table.add_column(name, justify="right")
    for key in (
        "peak_torque_Nm",
        "rms_torque_Nm",
        "peak_speed_rad_s",
        "peak_power_W",
        "peak_current_A",
        "rms_current_A",
        "max_adhesion_use",
    ):
        table.add_row(key, *wheels(summary[key]))
    con = Console()
    con.print(table)
    con.print(f"energy per metre: {summary['energy_per_m_J']:.4g} J/m")
    for what in ("motor", "grip"):
        ok = summary[f"{what}_ok"]
        if ok is None:
            continue
        where = summary[f"{what}_short_s"]
        span = ", ".join(f"{a:.3g}-{b:.3g} s" for a, b in where[:4])
        more = f" (+{len(where) - 4} more)" if len(where) > 4 else ""
        con.print(f"{what}: " + ("suffices" if ok else f"falls short at {span}{more}"))
    con.print(f"wrote {out}/sizing.json, duty.csv, torque_speed.png")


def register(app: typer.Typer) -> None:
    """Add the ``size`` command to ``app``."""

    @app.command("size", short_help="Size motors for a duty cycle (torque, speed, power, grip).")
    def size_cmd(
        scenario: Annotated[Path, typer.Argument(help="Sizing scenario TOML (see examples/).")],
        out: Annotated[Path, typer.Option("--out", "-o", help="Output directory.")],
        vehicle: Annotated[
            str | None,
            typer.Option("--vehicle", metavar="PRESET|FILE.toml", help=VEHICLE_HELP),
        ] = None,
    ) -> None:
        """Size the drive train for a duty cycle: the path ([reference]) driven rest to rest
        with a trapezoidal speed profile ([duty]: speed, acceleration, heading, payload) on
        the floor. Inverse dynamics (exact model) gives every wheel's torque; the result says
        per wheel the peak and RMS torque, peak speed and power, the energy per metre, and
        whether the [motor] (torque-speed and current limits) and the grip suffice, and
        where not. Writes OUT/sizing.json, OUT/duty.csv and OUT/torque_speed.png."""
        run_size(scenario, out, vehicle_spec=vehicle)
