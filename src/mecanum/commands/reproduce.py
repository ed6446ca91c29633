"""`mecanum reproduce`: the paper's whole study in one command."""

from __future__ import annotations

from typing import Annotated, Optional

import typer

from .options import OUT_HELP, check_parallel, output_dir


def register(app: typer.Typer) -> None:
    """Add the ``reproduce`` command to ``app``."""

    @app.command("reproduce", short_help="Regenerate the paper's whole study and report.html.")
    def reproduce_cmd(
        out: Annotated[str, typer.Option("--out", "-o", metavar="DIR", help=OUT_HELP)],
        quick: Annotated[
            bool,
            typer.Option(
                help="Quick look: 3 roller angles on concrete, a 10 s tracking run, only the "
                "paper's figures, none of our additions (tuned controllers, wheel slip, "
                "MuJoCo). Measured on 2 cores: about a quarter of the full run's time cold "
                "(both compiling their kernels first), about a third warm."
            ),
        ] = False,
        workers: Annotated[
            Optional[int],  # noqa: UP045 - typer needs Optional here
            typer.Option(help="Run the roller-angle batch on a local Dask cluster of N workers."),
        ] = None,
        scheduler: Annotated[
            Optional[str],  # noqa: UP045
            typer.Option(help="Address of an existing Dask scheduler to run the batch on."),
        ] = None,
    ) -> None:
        """Run everything the paper describes, in order: Table 1 (vehicle), Tables 2-4
        (adhesion from the shipped data), Tables 5-6 (rolling coefficients from synthetic
        coast-down data), Figs. 5-7 (roller-angle study, exact and printed models), Figs.
        9-12 (fuzzy sets, control surface), Fig. 13 (sinusoid tracking, fuzzy vs PID) and the
        errata of the printed equations; then where wheel slip matters (model slip against
        exact) and, with the mujoco extra installed, a reduced validation against a
        roller-level MuJoCo model (a line says when either is skipped). Writes every figure
        (PNG), every table (CSV) and one self-contained OUT/report.html that opens from disk
        with no network."""
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

        from ..studies.reproduce import progress_steps, reproduce

        check_parallel(workers, scheduler)  # before any work (and without the Dask extra)
        out = output_dir(out)
        console = Console(stderr=True)
        steps = progress_steps(quick)
        with Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            TimeElapsedColumn(),
            console=console,
            transient=False,
        ) as bar:
            task = bar.add_task("starting", total=steps)

            def progress(label: str) -> None:
                bar.update(task, description=label, advance=0 if label == "report" else 1)

            res = reproduce(
                out, quick=quick, progress=progress, workers=workers, scheduler=scheduler
            )
            bar.update(task, completed=steps, description="done")
        t = res.timings_s.get("total", 0.0)
        console.print(
            f"wrote {len(res.files)} files to {out} in {t:.1f} s; open {out / 'report.html'}"
        )
