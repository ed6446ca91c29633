"""`mecanum validate mujoco`: the reduced models against the roller-level MuJoCo model."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..errors import UserInputError
from .options import VEHICLE_HELP


def register(app: typer.Typer) -> None:
    """Add the ``validate`` sub-app (``mujoco``) to ``app``."""
    validate = typer.Typer(
        name="validate",
        help="Validate the reduced models against a roller-level physics engine.",
        no_args_is_help=True,
    )

    @validate.command("mujoco", short_help="exact and slip against a roller-level MuJoCo model.")
    def mujoco_cmd(
        out: Annotated[Path, typer.Option("--out", "-o", help="Output directory.")],
        angles: Annotated[
            str, typer.Option(help="Roller angles (deg), a list like 30,45,60.")
        ] = "30,45,60",
        surface: Annotated[str, typer.Option(help="Surface preset.")] = "concrete",
        contact: Annotated[
            str,
            typer.Option(help="MuJoCo contact settings, comma-separated; the first is primary."),
        ] = "stiff,default",
        quick: Annotated[
            bool, typer.Option(help="First angle only, fewer spheres, short runs (smoke test).")
        ] = False,
        workers: Annotated[int, typer.Option(help="MuJoCo runs in parallel (threads).")] = 2,
        vehicle: Annotated[
            str | None,
            typer.Option("--vehicle", metavar="PRESET|FILE.toml", help=VEHICLE_HELP),
        ] = None,
    ) -> None:
        """Run forward, lateral, diagonal and rotation at each roller angle and a curved run
        with mixed roller angles, in MuJoCo (each contact setting), the exact model and the
        model slip (when installed), from the exact model's steady state; steady twists,
        MuJoCo/exact ratios, a calibration of the reduced models' losses on forward,
        lateral and rotation at the middle angle with the rest held out. Writes
        OUT/validation.json, validation.csv, series/*.csv, speeds.png, ratios.png and
        model.xml. A few minutes on 2 cores (3-6 min measured on a shared machine; --quick
        about 1.5)."""
        from ..surface import surface_preset
        from ..validate.mjcf import CONTACT_SETTINGS, import_mujoco
        from ..validate.run import run_validation
        from .options import parse_angles_deg, resolve_vehicle

        veh = resolve_vehicle(vehicle)
        angle_list = parse_angles_deg(angles)
        contacts = [c.strip() for c in contact.split(",") if c.strip()]
        for c in contacts:
            if c not in CONTACT_SETTINGS:
                raise UserInputError("--contact", c, f"one of {sorted(CONTACT_SETTINGS)}")
        if not contacts:
            raise UserInputError("--contact", contact, "at least one contact setting")
        if not 1 <= workers <= 64:
            raise UserInputError("--workers", workers, "1..64")
        if out.exists() and not out.is_dir():
            raise UserInputError("--out", str(out), "a directory (this is a file)")
        surf = surface_preset(surface)
        import_mujoco()
        doc = run_validation(
            out,
            veh,
            surf,
            angle_list,
            contacts,
            quick=quick,
            workers=workers,
            progress=lambda s: typer.echo(s, err=True),
        )
        worst = doc["max_rel_error_held_out"]
        typer.echo(
            f"wrote {out}/validation.json: {len(doc['manoeuvres'])} manoeuvres, "
            f"reduced model {doc['speed_ratio_reduced_vs_mujoco']:.0f}x faster than MuJoCo"
            + ("" if worst is None else f", calibrated slip held-out error {100 * worst:.1f} %")
        )

    app.add_typer(validate)
