"""`mecanum identify`: floor experiments (paper section 2) -> coefficients with 95 % CIs."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from .options import OUT_HELP, output_dir

#: Width of the terminal table (characters; the issue's bound, our choice for 100-column
#: terminals and logs).
TABLE_WIDTH = 100


def run_identify(
    data: Path | str,
    out: Path | str,
    printed_sin: bool = False,
    vehicle: str = "paper-table-1",
    require_ci: bool = False,
    plots: bool = True,
    quiet: bool = False,
    force: bool = False,
) -> list:
    """Validate ``data``, identify every coefficient, write the outputs into ``out``.

    Nothing is written if the data are bad (all validation happens first; the output
    directory is staged), nor if the surface library would take a non-physical value or hold
    no surface (unless ``force``). Coefficients the data do not determine are printed as
    ``warning:`` lines. Returns the list of :class:`mecanum.identify.Estimate`.
    """
    from ..identify import identify, load_trials, rich_table, surface_library, write_outputs
    from ..identify.identifiability import print_warnings
    from .options import resolve_vehicle

    veh = resolve_vehicle(vehicle)
    data = Path(data)
    out = output_dir(str(out))
    trials = load_trials(data)
    with print_warnings():
        estimates = identify(trials, vehicle=veh, printed_form=printed_sin, require_ci=require_ci)
    paths = write_outputs(estimates, out, trials=trials, plots=plots, vehicle=veh, force=force)
    if not quiet:
        from rich.console import Console

        console = Console(width=min(TABLE_WIDTH, Console().width))
        console.print(rich_table(estimates, title=f"Identified coefficients ({data.name})"))
        if printed_sin:
            console.print(
                "note: rows 'coastdown-energy-printed-sin' use eq. 36 as printed (sin alpha);"
                " the corrected form (cos alpha, erratum 5) is 'coastdown-energy'."
            )
        for note in surface_library(estimates, force=force)[1]:
            console.print(f"note: {note}")
        for p in paths.values():
            console.print(f"wrote {p}")
    return estimates


def register(app: typer.Typer) -> None:
    """Add the ``identify`` command to ``app``."""

    @app.command(
        "identify", short_help="Adhesion and rolling-resistance coefficients from floor trials."
    )
    def identify_cmd(
        data: Annotated[
            Path,
            typer.Argument(
                help=(
                    "Trials file (.csv or .toml), one row per trial: surface, method "
                    "(tilt|tensile|breakaway|coastdown), direction (longitudinal|lateral for "
                    "tilt/tensile), trial, angle_deg, force_N, load_N, height_m, "
                    "slope_angle_deg, slope_distance_m, flat_distance_m, time_s; optional "
                    "source and *_resolution_* columns."
                )
            ),
        ],
        out: Annotated[
            str,
            typer.Option(
                "--out",
                metavar="DIR",
                help=(
                    "Output folder: coefficients.csv, surfaces.toml (for "
                    "`mecanum simulate --surfaces`), coastdown_comparison.csv, PNG figures. "
                    + OUT_HELP.split(": ", 1)[1]
                ),
            ),
        ],
        printed_sin: Annotated[
            bool,
            typer.Option(
                "--printed-sin",
                help=(
                    "Also report eq. 36 as printed, with sin(alpha) (erratum 5), beside the "
                    "corrected cos(alpha) form."
                ),
            ),
        ] = False,
        vehicle: Annotated[
            str,
            typer.Option(
                "--vehicle",
                metavar="PRESET|FILE.toml",
                help="Test vehicle (mass, wheel loads) for the coast-down fits: a preset "
                "name or a vehicle file.",
            ),
        ] = "paper-table-1",
        require_ci: Annotated[
            bool,
            typer.Option(
                "--require-ci",
                help=(
                    "Fail (exit 2) when a group has too few trials for a 95 % CI (n < 2, or "
                    "n < 3 for coast-down) instead of reporting the estimate without CI."
                ),
            ),
        ] = False,
        no_plots: Annotated[
            bool, typer.Option("--no-plots", help="Do not draw the PNG figures.")
        ] = False,
        quiet: Annotated[bool, typer.Option("--quiet", help="No terminal table.")] = False,
        force: Annotated[
            bool,
            typer.Option(
                "--force",
                help=(
                    "Write surfaces.toml even if an estimate is not physical (K < 0, F0 "
                    "outside 0..1, a fit that did not converge: left out, noted) or no "
                    "surface is complete."
                ),
            ),
        ] = False,
    ) -> None:
        """Identify adhesion (tilt eq. 31, tensile eq. 32) and rolling-resistance (F0, K:
        breakaway, coast-down eqs. 34-36) coefficients, with 95 % confidence intervals that
        combine the trial spread (Student t) and the instruments' resolution."""
        # a UserInputError propagates: mecanum.cli.main prints it on one line, exit code 2
        run_identify(
            data,
            out,
            printed_sin=printed_sin,
            vehicle=vehicle,
            require_ci=require_ci,
            plots=not no_plots,
            quiet=quiet,
            force=force,
        )
