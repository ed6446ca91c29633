"""Running a sweep: :func:`run_scenario_sweep` (chunked, resumable, in-process or on Dask).

Chunk ``i`` is :func:`.compute.compute_chunk` ``(plan, i)``, a pure function, handed to
:func:`mecanum.parallel.run_tasks` (in this process by default; a local cluster of
``workers``; or a running scheduler). Each finished chunk is written at once, atomically
(:mod:`.store`), by this process; a sweep that was interrupted (Ctrl-C, kill -9, a lost
machine) resumes from the chunks on disk when run again, and a worker lost mid-sweep only
makes Dask run its chunk again elsewhere. The table is assembled from the chunks in case
order, so it is bitwise the same whoever computed which chunk.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..errors import UserInputError
from ..parallel import ProgressFn, check_workers, executor, progress_callback
from .compute import chunk_scenarios, columns_of, compute_chunk, outputs_of
from .estimate import Estimate, check_estimate, estimate
from .output import trajectories_frame, write_outputs
from .schema import SweepPlan, check_scenario
from .store import check_sweep_dir, chunk_path, open_sweep_dir, read_chunk, write_chunk

FORMAT = "mecanum-scenario-sweep-1"
_TRAJ = ("trajectory_t", "trajectory_states")


@dataclass(frozen=True)
class SweepOutcome:
    """What :func:`run_scenario_sweep` wrote and computed: ``results`` (one row per case),
    ``files`` (name -> path), ``summary`` (``summary.json``), chunk counts of this call and
    reused from an earlier one, and the estimate said before starting."""

    out_dir: Path
    results: pd.DataFrame
    files: dict[str, Path]
    summary: dict[str, Any]
    chunks_computed: int
    chunks_reused: int
    estimate: Estimate | None

    def _repr_html_(self) -> str:  # Jupyter's rich display (mecanum.display)
        from ..display import html

        return html(self)

    def __repr__(self) -> str:  # one line, no arrays (mecanum.display)
        from ..display import text

        return text(self)


def validate_cases(plan: SweepPlan) -> None:
    """Build every case's scenario (the same schema as a single run) before anything runs:
    the first invalid case raises a :class:`UserInputError` naming it and its values."""
    for i in range(plan.n_chunks):
        _, scs = chunk_scenarios(plan, i)
        for sc in scs:
            check_scenario(sc, plan.where)


def manifest_of(plan: SweepPlan) -> dict[str, Any]:
    """The manifest of the plan's directory."""
    return {
        "format": FORMAT,
        "plan": plan.to_json(),
        "digest": plan.digest,
        "n_cases": plan.n_cases,
        "n_chunks": plan.n_chunks,
        "chunk_size": plan.chunk_size,
        "columns": list(columns_of(plan)),
    }


def assemble(plan: SweepPlan, chunks: list[dict[str, np.ndarray]]) -> pd.DataFrame:
    """The tidy table, in case order, from the chunks."""
    cols = columns_of(plan)
    df = pd.DataFrame({c: np.concatenate([ch[c] for ch in chunks]) for c in cols})
    df["case"] = df["case"].astype(np.int64)
    return df


def run_scenario_sweep(
    plan: SweepPlan,
    out_dir: str | Path,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: ProgressFn | Any | None = None,
    restart: bool = False,
    processes: bool = True,
    pilot: bool = True,
    say: Callable[[str], None] | None = None,
    figures: bool = True,
    _on_chunk: Callable[[int], None] | None = None,
    _stop_after: int | None = None,
) -> SweepOutcome:
    """Run (or resume) the sweep ``plan`` into ``out_dir`` (files: :mod:`.output`, chunks
    and manifest: :mod:`.store`).

    ``workers`` starts a local Dask cluster of that many single-threaded workers, separate
    processes unless ``processes=False`` (the summaries are Python code: threads of one
    process would share one interpreter lock); ``scheduler`` uses a running one. Before
    starting, the memory and (``pilot``) the time are estimated and passed to ``say``.
    ``figures=False`` writes the tables and summary only.
    ``restart`` discards the chunks of a different sweep in ``out_dir``. Test hooks:
    ``_on_chunk(i)`` after chunk i is written; ``_stop_after`` raises KeyboardInterrupt
    after that many new chunks, as an interruption would.
    """
    check_workers(workers)
    out = Path(out_dir)
    t_start = time.perf_counter()
    validate_cases(plan)
    same = check_sweep_dir(out, plan.digest, restart)  # read only: nothing written yet
    keep = plan.settings.keep_trajectories
    cols = columns_of(plan)
    extra_cols = _TRAJ if keep else ()
    chunks: list[dict[str, np.ndarray] | None] = []
    todo: list[int] = []
    for i in range(plan.n_chunks):
        ch = None
        if same:
            n_rows = len(plan.chunk_range(i))
            ch = read_chunk(chunk_path(out, i), cols, n_rows, plan.digest, extra_cols)
        chunks.append(ch)
        if ch is None:
            todo.append(i)
    reused = plan.n_chunks - len(todo)
    n_todo = sum(len(plan.chunk_range(i)) for i in todo)
    est = estimate(plan, n_todo, workers or 1, pilot and bool(todo))
    check_estimate(est)
    if say is not None:
        say(
            f"{plan.n_cases} cases in {plan.n_chunks} chunks of {plan.chunk_size} "
            f"({reused} done before, {len(todo)} to run)"
        )
        for line in est.lines():
            say(line)
    report = progress_callback(progress)
    done = [reused]

    def on_result(j: int, data: dict[str, np.ndarray]) -> None:
        i = todo[j]
        write_chunk(chunk_path(out, i), data, plan.digest)
        chunks[i] = data
        done[0] += 1
        report("sweep", done[0], plan.n_chunks)
        if _on_chunk is not None:
            _on_chunk(i)
        if _stop_after is not None and done[0] - reused >= _stop_after:
            raise KeyboardInterrupt("stopped by _stop_after (test hook)")

    # local workers share this machine's cores: each caps its kernel threads to its share
    threads = None if workers is None or scheduler else max(1, (os.cpu_count() or 1) // workers)
    tasks = [(plan, i, threads) for i in todo]
    # connected (cluster started, scheduler reached) before the first write: a bad
    # --workers or --scheduler leaves the directory as it was
    with executor(workers, scheduler, processes) as run:
        manifest_path = open_sweep_dir(out, manifest_of(plan), restart)
        report("sweep", done[0], plan.n_chunks)
        t_run = time.perf_counter()
        run(compute_chunk, tasks, on_result)
    t_run = time.perf_counter() - t_run
    df = assemble(plan, chunks)  # type: ignore[arg-type]
    trajectories = None
    if keep:
        trajectories = trajectories_frame(
            chunks[0]["trajectory_t"],  # type: ignore[index]
            np.concatenate([ch["trajectory_states"] for ch in chunks]),  # type: ignore[index]
            df["case"].to_numpy(),
        )
    extra = {
        "chunks": {"total": plan.n_chunks, "computed": len(todo), "reused": reused},
        "estimate": est.to_json(),
        "wall_time_s": {"run": t_run, "total": time.perf_counter() - t_start},
        "runner": "in-process"
        if workers is None and not scheduler
        else (f"scheduler {scheduler}" if scheduler else f"local cluster of {workers}"),
        "batching": (
            "one compiled closed loop per case (the tracking loop has no batch path)"
            if plan.tracking
            else f"simulate_batch, {plan.kernel_batch} vehicles per kernel call"
        ),
    }
    # The folder is the sweep's resumable workspace (manifest and chunks), so the finished
    # files are written into it one by one, each atomically, as the study sweep does; a
    # whole-folder swap would discard the chunks an interrupted rerun resumes from.
    files, summary = write_outputs(
        out,
        df,
        plan.to_json(),
        plan.columns,
        outputs_of(plan),
        plan.method,
        plan.settings.seed,
        extra,
        trajectories,
        figures,
    )
    files = {k: out / p.name for k, p in files.items()}
    files["manifest"] = manifest_path
    return SweepOutcome(out, df, files, summary, len(todo), reused, est)


def check_out_dir(out: Path) -> None:
    """Refuse an output path that is a file."""
    if out.exists() and not out.is_dir():
        raise UserInputError("--out", str(out), "a directory (this is a file)")
