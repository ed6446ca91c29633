"""`mecanum export mjcf` (the roller-level MuJoCo model of a vehicle preset) and
`mecanum export ros2` (its ros2_controllers `mecanum_drive_controller` parameters)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from ..errors import UserInputError


def export_mjcf(
    vehicle_name: str,
    out: Path,
    roller_angle_deg: str | None = None,
    surface_name: str = "concrete",
    rollers: int = 9,
    spheres: int | None = None,
    contact: str = "stiff",
) -> Path:
    """Write the MJCF of preset ``vehicle_name`` (optionally at other roller angles: one
    number or four, degrees) on ``surface_name`` to ``out``; compiled first with MuJoCo if
    it is installed, so that a file that MuJoCo rejects is never written."""
    import numpy as np

    from ..io import atomic_write_text
    from ..surface import surface_preset
    from ..validate.mjcf import CONTACT_SETTINGS, RollerDesign, build_mjcf
    from .options import parse_angle_set_deg, parse_angles_deg, resolve_vehicle

    vehicle = resolve_vehicle(vehicle_name, "VEHICLE")
    if roller_angle_deg is not None:
        parts = [p for p in str(roller_angle_deg).replace(",", " ").split() if p]
        if len(parts) == 4:
            try:
                angles = parse_angle_set_deg(roller_angle_deg)
            except UserInputError as e:
                raise UserInputError("--roller-angle-deg", roller_angle_deg, e.allowed) from None
        elif len(parts) == 1:
            angles = parse_angles_deg(roller_angle_deg, "--roller-angle-deg")
        else:
            raise UserInputError("--roller-angle-deg", roller_angle_deg, "one angle or four")
        vehicle = vehicle.with_roller_angles(np.radians(np.broadcast_to(angles, (4,))))
    if contact not in CONTACT_SETTINGS:
        raise UserInputError("--contact", contact, f"one of {sorted(CONTACT_SETTINGS)}")
    if out.exists() and out.is_dir():
        raise UserInputError("--out", str(out), "a file name (this is a directory)")
    design = (
        RollerDesign(count=rollers)
        if spheres is None
        else RollerDesign(count=rollers, spheres_per_roller=spheres)
    )
    model = build_mjcf(vehicle, surface_preset(surface_name), design, CONTACT_SETTINGS[contact])
    try:
        import mujoco  # noqa: F401
    except ImportError:
        pass
    else:
        model.compile()
    return atomic_write_text(out, model.xml)


def export_ros2(vehicle_name: str, out: Path, controller_name: str) -> Path:
    """Write OUT/<controller_name>.yaml, the ``mecanum_drive_controller`` parameters of
    preset ``vehicle_name`` (:mod:`mecanum.ros2`; 45 deg rollers only), staged and
    committed as a whole; returns the file's path."""
    from ..io import staged_output_dir
    from ..ros2 import mecanum_drive_controller_params, write_ros2_params
    from .options import output_dir, resolve_vehicle

    out = output_dir(str(out))
    params = mecanum_drive_controller_params(
        resolve_vehicle(vehicle_name, "VEHICLE"), controller_name=controller_name
    )
    name = f"{controller_name}.yaml"
    with staged_output_dir(out) as stage:
        write_ros2_params(stage / name, params)
    return out / name


def register(app: typer.Typer) -> None:
    """Add the ``export`` sub-app (``mjcf``, ``ros2``) to ``app``."""
    export = typer.Typer(
        name="export", help="Export a vehicle to other tools.", no_args_is_help=True
    )

    @export.command("mjcf", short_help="Roller-level MuJoCo model (MJCF) of a vehicle preset.")
    def mjcf_cmd(
        vehicle: Annotated[
            str, typer.Argument(help="Vehicle preset (paper-table-1) or vehicle file (.toml).")
        ],
        out: Annotated[Path, typer.Option("--out", "-o", help="Output MJCF file (.xml).")],
        roller_angle_deg: Annotated[
            Optional[str],  # noqa: UP045 - typer needs Optional
            typer.Option(help="Roller angle(s) in degrees: one, or four for wheels 1..4."),
        ] = None,
        surface: Annotated[str, typer.Option(help="Surface preset (friction, resistance).")] = (
            "concrete"
        ),
        rollers: Annotated[int, typer.Option(help="Rollers per wheel (paper: 9).")] = 9,
        spheres: Annotated[
            Optional[int],  # noqa: UP045
            typer.Option(help="Spheres per roller (default 31)."),
        ] = None,
        contact: Annotated[str, typer.Option(help="Contact setting: stiff or default.")] = (
            "stiff"
        ),
    ) -> None:
        """Write the vehicle as an MJCF model for MuJoCo: chassis on a free joint, four hubs
        on hinges driven by torque motors (motor1..4, ctrl in N m), free-spinning rollers
        shaped to keep the wheel's circle, the floor's friction and rolling resistance.
        Open it with `python -m mujoco.viewer --mjcf FILE`. See docs/validation.md."""
        path = export_mjcf(vehicle, out, roller_angle_deg, surface, rollers, spheres, contact)
        typer.echo(f"wrote {path}")

    @export.command("ros2", short_help="mecanum_drive_controller parameters (ROS 2) of a vehicle.")
    def ros2_cmd(
        vehicle: Annotated[
            str, typer.Argument(help="Vehicle preset (paper-table-1) or vehicle file (.toml).")
        ],
        out: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")],
        controller_name: Annotated[
            str, typer.Option(help="Name of the controller in the parameter file.")
        ] = "mecanum_drive_controller",
    ) -> None:
        """Write OUT/<controller>.yaml with the ros__parameters of ros2_controllers'
        mecanum_drive_controller: kinematics.wheels_radius,
        kinematics.sum_of_robot_center_projection_on_X_Y_axis (half wheelbase + half track)
        and the four *_wheel_command_joint_names. ROS's order front-left, front-right,
        rear-right, rear-left is our wheels 1, 2, 4, 3; the controller has no roller angle,
        so only 45 deg vehicles are exported. See docs/own_robot.md."""
        path = export_ros2(vehicle, out, controller_name)
        typer.echo(f"wrote {path}")

    app.add_typer(export)
