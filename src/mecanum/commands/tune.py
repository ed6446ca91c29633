"""`mecanum tune`: robust CMA-ES tuning of the tracking controller of a scenario."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..errors import UserInputError
from .options import OUT_HELP, check_choice, choices, output_dir

#: Controller kinds (as in mecanum.tracking.robust_tuning, slow to import for --help).
KINDS = ("fuzzy", "pid")


def run_tune(
    scenario_path: Path | str,
    out: Path | str,
    controller: str = "fuzzy",
    budget: int = 300,
    seed: int = 0,
    plants: int = 4,
    quiet: bool = False,
) -> dict:
    """Validate everything, tune, write OUT (see :func:`register`); returns tuning.json's
    content without the history."""
    check_choice("--controller", controller, KINDS)
    if budget < 2:
        raise UserInputError("--budget", budget, "an integer >= 2 (candidate evaluations)")
    if seed < 0:
        raise UserInputError("--seed", seed, "an integer >= 0")
    if not 1 <= plants <= 20:
        raise UserInputError("--plants", plants, "an integer in 1..20")
    out = output_dir(str(out))
    from .track import check_track_size

    scenario_path = Path(scenario_path)
    check_track_size(scenario_path)
    from ..tracking import load_tracking_scenario
    from ..tracking.robust_tuning import tune

    sc = load_tracking_scenario(scenario_path)
    res = tune(sc, controller, budget=budget, seed=seed, n_plants=plants)
    res.write(out)
    summary = {k: v for k, v in res.summary().items() if k != "history"}
    if not quiet:
        nominal = {c: next(iter(d.values())) for c, d in res.scores.items()}
        start = {c: next(iter(d.values())) for c, d in res.start_scores.items()}
        typer.echo(
            f"tuned {controller} in {res.evaluations} evaluations ({res.wall_time_s:.1f} s): "
            f"score {res.start_score:.4g} -> {res.score:.4g}; nominal RMS "
            + ", ".join(f"{c} {start[c] * 1e3:.3g} -> {nominal[c] * 1e3:.3g} mm" for c in nominal)
        )
        typer.echo(f"wrote {out}/controller.toml, tuning.json, convergence.png")
    return summary


def register(app: typer.Typer) -> None:
    """Add the ``tune`` command to ``app``."""

    @app.command("tune", short_help="Tune the fuzzy controller or the PID (CMA-ES, robust).")
    def tune_cmd(
        scenario: Annotated[
            Path, typer.Argument(help="Tracking scenario TOML (see examples/track_*.toml).")
        ],
        out: Annotated[str, typer.Option("--out", "-o", metavar="DIR", help=OUT_HELP)],
        controller: Annotated[
            str,
            typer.Option(
                metavar=choices(KINDS),
                help="fuzzy: membership breakpoints, universes and output scale of the "
                "paper's controller and its integral gain (fuzzy PD + I); pid: kp, kd, ki.",
            ),
        ] = "fuzzy",
        budget: Annotated[
            int,
            typer.Option(
                help="Candidate evaluations (each: 3 cases x --plants closed-loop runs); "
                "300 takes about a minute."
            ),
        ] = 300,
        seed: Annotated[int, typer.Option(help="Seed of the plants and of CMA-ES.")] = 0,
        plants: Annotated[
            int, typer.Option(help="Plants of the robust objective: nominal + perturbed.")
        ] = 4,
    ) -> None:
        """Tune the scenario's controller with CMA-ES on a robust objective: the scenario,
        an offset start and a torque disturbance, each on the nominal and on perturbed
        vehicles and floors (mass, F0, K, adhesion; other floor presets), scored by the
        RMS cross-track error plus a chatter penalty.

        Writes OUT/controller.toml (read by mecanum track SCENARIO --controller-file
        OUT/controller.toml), OUT/tuning.json (best score, per-scenario RMS, history) and
        OUT/convergence.png. Deterministic for a given --seed. See docs/controller.md."""
        run_tune(scenario, out, controller, budget, seed, plants)
