"""`mecanum track`: closed-loop trajectory tracking of one scenario file (paper section 4)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..errors import UserInputError


def run_track(
    scenario_path: Path,
    out: Path,
    controller: str | None = None,
    engine: str = "compiled",
    compare: bool = True,
    quiet: bool = False,
) -> dict:
    """Run a tracking scenario and write its outputs (see :func:`register`). Everything is
    validated and simulated before anything is written. Returns the metrics dict."""
    from ..tracking import (
        CONTROLLERS,
        ENGINES,
        load_tracking_scenario,
        run_tracking,
        write_tracking_outputs,
    )

    if controller is not None and controller not in CONTROLLERS:
        raise UserInputError("--controller", controller, " or ".join(CONTROLLERS))
    if engine not in ENGINES:
        raise UserInputError("--engine", engine, " or ".join(ENGINES))
    sc = load_tracking_scenario(scenario_path)
    kind = controller or sc.controller.kind
    main = run_tracking(sc, kind, engine=engine)
    others = []
    if compare:
        other = "pid" if kind == "fuzzy" else "fuzzy"
        others.append(run_tracking(sc, other, engine=engine))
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
    Console().print(
        f"wrote {out}/trajectory.csv, metrics.json, comparison.csv, path.png, errors.png, "
        "memberships.png, control_surface.png"
    )


def register(app: typer.Typer) -> None:
    """Add the ``track`` command to ``app``."""

    @app.command(
        "track", short_help="Closed-loop path tracking with the paper's fuzzy controller or PID."
    )
    def track_cmd(
        scenario: Annotated[
            Path, typer.Argument(help="Tracking scenario TOML (see examples/track_*.toml).")
        ],
        out: Annotated[Path, typer.Option("--out", "-o", help="Output directory.")],
        controller: Annotated[
            str | None,
            typer.Option(
                help="fuzzy (the paper's controller) or pid (baseline); "
                "default: the kind in the scenario's controller table."
            ),
        ] = None,
        engine: Annotated[
            str,
            typer.Option(
                help="compiled (whole loop in numba, fast) or simulate (the controller as a "
                "callable drive of mecanum.simulate.simulate)."
            ),
        ] = "compiled",
        compare: Annotated[
            bool, typer.Option(help="Also run the other controller and write the comparison.")
        ] = True,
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
        run_track(scenario, out, controller, engine, compare)
