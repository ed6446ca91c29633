"""`mecanum study ...`: the roller-angle study, the errata comparison and distributed sweeps."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Optional

import typer

from ..errors import UserInputError
from .options import (
    OUT_HELP,
    VEHICLE_HELP,
    check_choice,
    check_parallel,
    check_positive,
    check_run,
    choices,
    model_names,
    output_dir,
)

_WORKERS_HELP = (
    "Run on a Dask LocalCluster of N single-threaded workers started here (threads in this "
    "process). Results are identical to the in-process run."
)
_SWEEP_WORKERS_HELP = _WORKERS_HELP + " Add --processes for separate worker processes."
_SCHEDULER_HELP = "Run on an existing Dask scheduler, e.g. tcp://10.0.0.5:8786."


def _progress(quiet: bool):
    from contextlib import nullcontext

    if quiet:
        return nullcontext(None)
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TimeElapsedColumn(),
        transient=True,
    )


def _surfaces(names: list[str] | None, library: Path | None):
    from ..studies.roller_angle import resolve_surfaces
    from ..surface import load_surface_library

    lib = load_surface_library(library) if library else None
    return resolve_surfaces(names or ["concrete"], lib)


def _check_sweep_out(out: str) -> Path:
    """A sweep's folder is a working folder (chunks, manifest), not replaced as a whole:
    it must be new, empty or a sweep's; checked before any work."""
    from ..io import check_output_dir

    p = Path(out)
    if p.is_dir() and (p / "manifest.json").exists():
        return p  # the same or another sweep: run_sweep decides (resume or --restart)
    if p.is_dir() and any(p.iterdir()):
        raise UserInputError("--out", out, "a new or empty folder, or a sweep's folder")
    check_output_dir(out)
    return p


def _check_study_size(n_vehicles: int, duration: float, dt: float) -> None:
    """Refuse a roller-angle batch too large for memory (:mod:`mecanum.limits`)."""
    from ..limits import BYTES_PER_BATCH_ROW, check_run_memory

    rec = max(1, round(0.01 / dt))  # the study keeps about every 10 ms
    hint = "a shorter --duration, a larger --dt, or fewer angles, floors or models"
    check_run_memory(duration, dt, rec, n_vehicles, "--duration", BYTES_PER_BATCH_ROW, hint)


def register(app: typer.Typer) -> None:
    """Add the ``study`` sub-app (``roller-angle``, ``errata``, ``sweep``) to ``app``."""
    study = typer.Typer(
        name="study",
        help=(
            "Studies: the roller-angle study of the paper's section 3 (Figs. 5-7, traction, "
            "lateral/yaw authority, efficiency), the printed model against the exact one "
            "(errata), and chunked, resumable sweeps on Dask."
        ),
        no_args_is_help=True,
    )

    @study.command("roller-angle", short_help="Roller-angle study (paper section 3, Figs. 5-7).")
    def roller_angle_cmd(
        out: Annotated[str, typer.Option("--out", "-o", metavar="DIR", help=OUT_HELP)],
        angles: Annotated[
            str,
            typer.Option(
                help="Roller angles (deg): START:STOP:STEP (inclusive) or a list 40,45,50."
            ),
        ] = "30:60:5",
        angle_set: Annotated[
            Optional[list[str]],  # noqa: UP045 - typer needs Optional
            typer.Option(
                "--angle-set",
                help="Per-wheel angles (deg) for wheels 1..4, e.g. 40,45,45,40 (exact model "
                "only; repeatable).",
            ),
        ] = None,
        surface: Annotated[
            Optional[list[str]],  # noqa: UP045
            typer.Option(help="Surface name (repeatable) or 'all'. Default: concrete."),
        ] = None,
        surfaces: Annotated[
            Optional[Path],  # noqa: UP045
            typer.Option(help="Surface library TOML (as written by `mecanum identify`)."),
        ] = None,
        model: Annotated[
            Optional[list[str]],  # noqa: UP045
            typer.Option(
                metavar=choices(model_names()),
                help="Dynamic model (repeatable). Default: exact and paper (the no-slip "
                "models); add --model slip for wheel slip on the floor (no lateral/yaw "
                "authority table; efficiency forward and lateral only).",
            ),
        ] = None,
        duration: Annotated[float, typer.Option(help="Run length (s) (paper: 25 s).")] = 25.0,
        dt: Annotated[float, typer.Option(help="RK4 step (s).")] = 0.001,
        speed: Annotated[
            float, typer.Option(help="Common cruising speed of the efficiency table (m/s).")
        ] = 0.5,
        workers: Annotated[
            Optional[int], typer.Option(help=_WORKERS_HELP)  # noqa: UP045
        ] = None,
        scheduler: Annotated[
            Optional[str], typer.Option(help=_SCHEDULER_HELP)  # noqa: UP045
        ] = None,
        quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress or table.")] = False,
        vehicle: Annotated[
            Optional[str],  # noqa: UP045
            typer.Option("--vehicle", metavar="PRESET|FILE.toml", help=VEHICLE_HELP),
        ] = None,
    ) -> None:
        """Run the paper's case (M1..M4 = 0.1 N m from rest) for every roller angle,
        surface and model in one batch and write OUT/roller_angle_summary.csv (steady
        speed, time to 2/3 of it with the closed form tau ln 3, energy, adhesion use),
        traction.csv, lateral_yaw.csv, efficiency.csv (energy per metre for forward,
        lateral and diagonal travel at --speed), speed_vs_time.csv, the figures
        fig5_vx_vy.png, fig6_speed_40_45.png, fig7_time_to_two_thirds.png, lateral_yaw.png,
        efficiency.png, traction.png and study.json."""
        from ..studies.roller_angle import MODELS as STUDY_MODELS
        from ..studies.roller_angle import run_roller_angle_study
        from .options import parse_angle_set_deg, parse_angles_deg, resolve_vehicle

        veh = resolve_vehicle(vehicle)
        sets: list = list(parse_angles_deg(angles)) if angles else []
        sets += [parse_angle_set_deg(s) for s in angle_set or []]
        models = tuple(model or STUDY_MODELS)
        for m in models:
            check_choice("--model", m, model_names())
        check_run(duration, dt)
        check_positive("--speed", speed)
        check_parallel(workers, scheduler)
        surfs = _surfaces(surface, surfaces)
        _check_study_size(len(sets) * len(surfs) * len(models), duration, dt)
        out = output_dir(out)
        with _progress(quiet) as prog:
            res = run_roller_angle_study(
                sets,
                surfs,
                out,
                models=models,
                duration_s=duration,
                dt_s=dt,
                workers=workers,
                scheduler=scheduler,
                progress=prog,
                efficiency_speed_m_s=speed,
                vehicle=veh,
            )
        if not quiet:
            _print_study(res)

    @study.command("errata", short_help="The paper's printed model against the exact one.")
    def errata_cmd(
        out: Annotated[str, typer.Option("--out", "-o", metavar="DIR", help=OUT_HELP)],
        surface: Annotated[str, typer.Option(help="Surface name.")] = "concrete",
        surfaces: Annotated[
            Optional[Path],  # noqa: UP045
            typer.Option(help="Surface library TOML."),
        ] = None,
        angles: Annotated[
            str, typer.Option(help="Roller angles (deg) of the tables (START:STOP:STEP or list).")
        ] = "30:60:5",
        dt: Annotated[float, typer.Option(help="RK4 step (s).")] = 0.001,
        model: Annotated[
            Optional[list[str]],  # noqa: UP045
            typer.Option(
                metavar=choices(model_names()),
                help="Also show this model beside exact and printed where a run makes sense "
                "(errata 3, 4, 7; repeatable), e.g. slip.",
            ),
        ] = None,
        quiet: Annotated[
            bool, typer.Option("--quiet", "-q", help="No progress or summary.")
        ] = False,
        vehicle: Annotated[
            Optional[str],  # noqa: UP045
            typer.Option("--vehicle", metavar="PRESET|FILE.toml", help=VEHICLE_HELP),
        ] = None,
    ) -> None:
        """Take each erratum of the printed model in turn (delta-dependent inertia, yaw
        lever, torque patterns, missing Coriolis coupling, coast-down sin/cos, yaw-inertia
        cos^2, literal -4Mc) and write OUT/erratumN.csv, PNG figures, errata.md,
        errata.html and errata.json."""
        from ..studies.errata import check_errata_inputs, run_errata
        from .options import parse_angles_deg, resolve_vehicle

        veh = resolve_vehicle(vehicle)
        a = parse_angles_deg(angles)
        for m in model or []:
            check_choice("--model", m, model_names())
        surf = _surfaces([surface], surfaces)[0]
        check_errata_inputs(veh, surf, dt)
        out = output_dir(out)
        with _progress(quiet) as prog:
            res = run_errata(out, veh, surf, a, dt, prog, extra_models=tuple(model or ()))
        if not quiet:
            for r in res.results:
                typer.echo(f"erratum {r.number}: {r.title}")
            typer.echo(f"wrote {len(res.files)} files to {out}")

    @study.command("sweep", short_help="K/F0 Monte Carlo or grid of the straight run (a sweep).")
    def sweep_cmd(
        out: Annotated[str, typer.Option("--out", "-o", metavar="DIR", help=OUT_HELP)],
        kind: Annotated[
            str,
            typer.Option(
                metavar="[monte-carlo|grid]",
                help="monte-carlo (K, F0 ~ normal) or grid (angle x surface x torque).",
            ),
        ] = "monte-carlo",
        samples: Annotated[int, typer.Option(help="Monte Carlo draws.")] = 256,
        k_std: Annotated[
            float, typer.Option("--k-std", help="Standard error of K (s/m) (Monte Carlo).")
        ] = 0.002,
        f0_std: Annotated[
            float, typer.Option("--f0-std", help="Standard error of F0 (-) (Monte Carlo).")
        ] = 0.005,
        seed: Annotated[int, typer.Option(help="Root seed (chunk seeds derive from it).")] = 0,
        chunk_size: Annotated[int, typer.Option(help="Cases per chunk / task.")] = 32,
        angles: Annotated[
            str, typer.Option(help="Roller angles (deg) (grid: all; Monte Carlo: the first).")
        ] = "45",
        surface: Annotated[
            Optional[list[str]],  # noqa: UP045
            typer.Option(help="Surfaces (grid: all; Monte Carlo: the first). Default concrete."),
        ] = None,
        surfaces: Annotated[
            Optional[Path],  # noqa: UP045
            typer.Option(help="Surface library TOML."),
        ] = None,
        torques: Annotated[
            str, typer.Option(help="Equal wheel torques (N m), list (grid: all; MC: the first).")
        ] = "0.1",
        duration: Annotated[float, typer.Option(help="Run length (s).")] = 25.0,
        dt: Annotated[float, typer.Option(help="RK4 step (s).")] = 0.001,
        model: Annotated[
            str, typer.Option(metavar=choices(model_names()), help="Dynamic model.")
        ] = "exact",
        workers: Annotated[
            Optional[int], typer.Option(help=_SWEEP_WORKERS_HELP)  # noqa: UP045
        ] = None,
        scheduler: Annotated[
            Optional[str], typer.Option(help=_SCHEDULER_HELP)  # noqa: UP045
        ] = None,
        processes: Annotated[
            bool, typer.Option(help="LocalCluster workers as processes (default: threads).")
        ] = False,
        restart: Annotated[
            bool, typer.Option(help="Discard the chunks of a different sweep in OUT.")
        ] = False,
        figures: Annotated[bool, typer.Option(help="Draw the figure (PNG).")] = True,
        quiet: Annotated[
            bool, typer.Option("--quiet", "-q", help="No estimate, progress or summary.")
        ] = False,
    ) -> None:
        """Run a sweep of the paper's straight run (equal torques from rest) into OUT, as
        `mecanum sweep` runs a scenario with a sweep table (the same chunks, resume and
        Dask runners): OUT/results.csv and results.parquet (one row per case: the varied
        keys, every summary quantity and the closed-form v*, tau, t_2/3), summary.json,
        outputs_vs_parameters.png, manifest.json and chunks/. Re-running the same command
        resumes an interrupted sweep from the chunks already written; the result is the
        same for the same seed whatever --workers / --scheduler."""
        from ..studies.sweep import KINDS, SweepSpec, check_sweep_size, run_sweep
        from .options import parse_angles_deg

        check_choice("--kind", kind, KINDS)
        check_choice("--model", model, model_names())
        a = parse_angles_deg(angles)
        tq = []
        for tok in torques.split(","):
            try:
                tq.append(float(tok))
            except ValueError:
                raise UserInputError("--torques", torques, "a list of numbers (N m)") from None
        check_run(duration, dt)
        for name, v in (("--k-std", k_std), ("--f0-std", f0_std)):
            if not (math.isfinite(v) and v >= 0):
                raise UserInputError(name, v, "a finite number >= 0")
        check_parallel(workers, scheduler)
        surfs = _surfaces(surface, surfaces)
        spec = SweepSpec(
            kind=kind,
            surfaces=tuple(s.name for s in surfs),
            library=None if surfaces is None else str(surfaces),
            angles_deg=a,
            torques_Nm=tuple(tq),
            n_samples=samples,
            K_std_s_per_m=k_std,
            F0_std=f0_std,
            seed=seed,
            chunk_size=chunk_size,
            duration_s=duration,
            dt_s=dt,
            model=model,
        )
        check_sweep_size(spec)
        _check_sweep_out(out)
        from ..plots import use_headless_backend

        use_headless_backend()
        say = None if quiet else (lambda line: typer.echo(line, err=True))
        with _progress(quiet) as prog:
            res = run_sweep(
                spec, out, workers, scheduler, prog, restart, processes, figures, not quiet, say
            )
        if not quiet:
            s = res.summary
            typer.echo(
                f"{s['n_cases']} cases ({res.chunks_computed} chunks computed, "
                f"{res.chunks_reused} reused) -> {res.files['results_csv']}"
            )
            for c in ("final_speed_m_s", "v_star_closed_m_s", "time_to_two_thirds_v_star_s"):
                q = s["outputs"].get(c, {})
                if q.get("n_finite"):
                    typer.echo(
                        f"  {c}: mean {q['mean']:.6g}, std {q['std']:.3g}, "
                        f"5-95 % [{q['q05']:.6g}, {q['q95']:.6g}]"
                    )

    app.add_typer(study, name="study")


def _print_study(res) -> None:
    from rich.console import Console
    from rich.table import Table

    df = res.tables["summary"]
    table = Table(title="mecanum study roller-angle: paper case (M_i = 0.1 N m)")
    for c in ("case", "surface", "model", "v*", "t_2/3 sim", "t_2/3 closed", "max adhesion"):
        table.add_column(c, justify="right")
    for r in df.itertuples(index=False):
        table.add_row(
            str(r.case),
            r.surface,
            r.model,
            f"{r.v_star_m_s:.4f}",
            f"{r.t_two_thirds_s:.3f}",
            f"{r.t_two_thirds_closed_s:.3f}",
            f"{r.max_adhesion_use:.3f}",
        )
    Console().print(table)
    Console().print(f"wrote {len(res.files)} files to {res.out_dir}")
