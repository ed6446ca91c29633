"""`mecanum identify-log`: a drive log (CSV or ROS 2 bag) -> K, F0 with 95 % CIs."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def _names(text: str, what: str, n: int = 4) -> list[str]:
    from ..errors import UserInputError

    parts = [p.strip() for p in text.split(",")]
    if len(parts) != n or not all(parts):
        raise UserInputError(what, text, f"{n} comma-separated values (wheels 1..4)")
    return parts


def _signs(text: str) -> list[float]:
    from ..errors import UserInputError

    out = []
    for p in _names(text, "--joint-signs"):
        if p not in ("1", "+1", "-1"):
            raise UserInputError("--joint-signs", text, "four values, each +1 or -1")
        out.append(float(p))
    return out


def fit_table(estimates) -> str:
    """CSV text of the measured and fitted wheel speeds along the log (t_s, phi_dot_i_rad_s
    and phi_dot_fit_i_rad_s, the fit including its speed offsets; :mod:`mecanum.columns`)."""
    import pandas as pd

    from .. import columns as C

    fit = estimates[0].extra["fit"]
    cols = {C.T: fit.t}
    for i in range(4):
        cols[C.WHEEL_RATES[i]] = fit.measured_rates[:, i]
        cols[C.WHEEL_RATES_FIT[i]] = fit.fitted_rates[:, i]
    return pd.DataFrame(cols).to_csv(index=False, float_format="%.6g")


def run_identify_log(
    log: Path,
    out: Path,
    vehicle: str = "paper-table-1",
    surface: str = "floor",
    adhesion_from: str = "concrete",
    fit_spin_inertia: bool = False,
    use_odometry: bool = True,
    dt_s: float | None = None,
    joint_topic: str | None = None,
    joints: str | None = None,
    joint_signs: str | None = None,
    odom_topic: str | None = None,
    force: bool = False,
    quiet: bool = False,
) -> list:
    """Read ``log``, fit K and F0 (and J1), write coefficients.csv, surfaces.toml and
    log_fit.csv into ``out`` (staged: nothing is written on an error). Returns the
    estimates."""
    import re

    from ..errors import UserInputError
    from ..identify import rich_table, surface_library, write_outputs
    from ..identify.drive_log import load_drive_log
    from ..identify.identifiability import print_warnings
    from ..identify.log_fit import identify_log
    from ..surface import SURFACE_PRESETS
    from .options import resolve_vehicle

    veh = resolve_vehicle(vehicle)
    if not re.fullmatch(r"[A-Za-z0-9_-]+", surface):
        raise UserInputError("--surface", surface, "a name of letters, digits, '_' or '-'")
    if adhesion_from not in SURFACE_PRESETS:
        raise UserInputError("--adhesion-from", adhesion_from, f"one of {sorted(SURFACE_PRESETS)}")
    bag: dict = {}
    if joint_topic is not None:
        bag["joint_topic"] = joint_topic
    if joints is not None:
        bag["joints"] = _names(joints, "--joints")
    if joint_signs is not None:
        bag["signs"] = _signs(joint_signs)
    if odom_topic is not None:
        bag["odom_topic"] = odom_topic or None
    if bag and not log.is_dir():
        raise UserInputError(
            "LOG", str(log), "a ROS 2 bag directory (--joint-topic, --joints, --joint-signs and "
            "--odom-topic apply to bags only)",
        )  # fmt: skip
    if dt_s is not None and not (0 < dt_s <= 0.05):
        raise UserInputError("--dt", dt_s, "0 < dt <= 0.05 (seconds)")
    data = load_drive_log(log, **bag)
    with print_warnings():
        estimates = identify_log(
            data, veh, surface, fit_spin_inertia=fit_spin_inertia, use_odometry=use_odometry,
            dt_s=dt_s, adhesion_from=adhesion_from,
        )  # fmt: skip
    presets = {surface: SURFACE_PRESETS[adhesion_from]}
    paths = write_outputs(
        estimates, out, presets=presets, plots=False, force=force,
        extra_files={"log_fit.csv": fit_table(estimates)},
    )  # fmt: skip
    if not quiet:
        from rich.console import Console

        fit = estimates[0].extra["fit"]
        console = Console()
        console.print(rich_table(estimates, title=f"Identified from {log.name}"))
        console.print(
            f"fit: {fit.n_simulations} simulations at dt = {fit.dt_s:g} s in {fit.wall_s:.2f} s;"
            f" wheel-speed offsets {', '.join(f'{b:.3g}' for b in fit.speed_offsets_rad_s)}"
            " rad/s; residual RMS " + ", ".join(f"{r:.3g}" for r in fit.residual_rms[:4]) + " rad/s"
        )
        for note in surface_library(estimates, presets, force=force)[1]:
            console.print(f"note: {note}")
        for p in paths.values():
            console.print(f"wrote {p}")
    return estimates


def register(app: typer.Typer) -> None:
    """Add the ``identify-log`` command to ``app``."""

    @app.command("identify-log")
    def identify_log_cmd(
        log: Annotated[
            Path,
            typer.Argument(
                help=(
                    "Drive log: a CSV with the columns of trajectory.csv (t in s, M_1..M_4 in N m, "
                    "phi_dot_1..phi_dot_4 in rad/s, optional vx, vy, omega, X, Y, psi), or a "
                    "ROS 2 bag directory (sqlite3 or MCAP) with sensor_msgs/JointState and "
                    "optional nav_msgs/Odometry."
                )
            ),
        ],
        out: Annotated[
            Path,
            typer.Option(
                "--out", help="Output directory: coefficients.csv, surfaces.toml, log_fit.csv."
            ),
        ],
        vehicle: Annotated[
            str,
            typer.Option(
                "--vehicle",
                metavar="PRESET|FILE.toml",
                help="The logging vehicle: a preset name or a vehicle file.",
            ),
        ] = "paper-table-1",
        surface: Annotated[
            str, typer.Option("--surface", help="Name of the floor in the outputs.")
        ] = "floor",
        adhesion_from: Annotated[
            str,
            typer.Option(
                "--adhesion-from",
                help="Preset whose adhesion fills surfaces.toml (a log does not measure it).",
            ),
        ] = "concrete",
        fit_spin_inertia: Annotated[
            bool,
            typer.Option("--fit-spin-inertia", help="Also fit the wheel spin inertia J1."),
        ] = False,
        no_odometry: Annotated[
            bool, typer.Option("--no-odometry", help="Ignore logged odometry twist.")
        ] = False,
        dt: Annotated[
            float | None,
            typer.Option("--dt", help="Simulation step [s] (default 0.001)."),
        ] = None,
        joint_topic: Annotated[
            str | None,
            typer.Option("--joint-topic", help="Bag: JointState topic (default /joint_states)."),
        ] = None,
        joints: Annotated[
            str | None,
            typer.Option(
                "--joints",
                help=(
                    "Bag: joint names of wheels 1..4 (FL, FR, RL, RR), comma-separated "
                    "(default front_left_wheel_joint,front_right_wheel_joint,"
                    "rear_left_wheel_joint,rear_right_wheel_joint)."
                ),
            ),
        ] = None,
        joint_signs: Annotated[
            str | None,
            typer.Option(
                "--joint-signs",
                help="Bag: +1/-1 per wheel so that positive rolls forward (default 1,1,1,1).",
            ),
        ] = None,
        odom_topic: Annotated[
            str | None,
            typer.Option("--odom-topic", help="Bag: Odometry topic (default /odom; '' = none)."),
        ] = None,
        force: Annotated[
            bool,
            typer.Option(
                "--force",
                help="Write surfaces.toml even if an estimate is not physical (it is left out).",
            ),
        ] = False,
        quiet: Annotated[bool, typer.Option("--quiet", help="No terminal table.")] = False,
    ) -> None:
        """Identify the rolling resistance (K, F0; optionally the wheel spin inertia) from a
        drive log by simulating the logged manoeuvre with the logged torques and fitting the
        logged wheel speeds, with 95 % confidence intervals."""
        run_identify_log(
            log, out, vehicle=vehicle, surface=surface, adhesion_from=adhesion_from,
            fit_spin_inertia=fit_spin_inertia, use_odometry=not no_odometry, dt_s=dt,
            joint_topic=joint_topic, joints=joints, joint_signs=joint_signs,
            odom_topic=odom_topic, force=force, quiet=quiet,
        )  # fmt: skip
