"""What a sweep will cost, said before it starts: memory from the plan, time from a pilot.

Memory (bytes, float64): per task, the recorded states of one kernel call
(n_rec x kernel_batch x 6) plus the derived signals of the one case being summarised
(n_rec x 40, our round figure for wheel rates, resistances, forces, adhesion use, ...);
the results table (cases x columns); kept trajectories (cases x n_rec / downsample x 6).
Time: a pilot of a few cases of the first chunk, timed after one warm-up case (compile or
cache load), scaled to the cases still to run; with a small pilot batch the kernel runs
its serial path, so the figure is an upper estimate for large kernel batches.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from .compute import chunk_scenarios, columns_of
from .schema import SweepPlan

#: Cases in the timed pilot (our choice: a fraction of a second for typical runs).
PILOT_CASES = 8


@dataclass(frozen=True)
class Estimate:
    """Memory [bytes] and time [s] of a sweep (see the module docstring)."""

    cases_to_run: int
    task_memory_bytes: int
    table_bytes: int
    trajectory_bytes: int
    pilot_cases: int
    seconds_per_case: float | None
    seconds: float | None
    parallel: int

    def lines(self) -> list[str]:
        mb = 1e-6
        line = (
            f"memory: {self.task_memory_bytes * mb:.1f} MB per task, results table "
            f"{self.table_bytes * mb:.2f} MB"
        )
        if self.trajectory_bytes:
            line += f", kept trajectories {self.trajectory_bytes * mb:.1f} MB"
        out = [line]
        if self.seconds is not None:
            out.append(
                f"time: ~{self.seconds:.1f} s for {self.cases_to_run} cases "
                f"({self.seconds_per_case * 1e3:.2f} ms per case from a pilot of "
                f"{self.pilot_cases}, on {self.parallel} worker(s); upper estimate)"
            )
        return out

    def to_json(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def estimate(plan: SweepPlan, cases_to_run: int, parallel: int = 1, pilot: bool = True) -> Estimate:
    """Memory and (with ``pilot``) time of running ``cases_to_run`` cases of ``plan``."""
    from .compute import _run_open_loop, _run_tracking

    _, scs = chunk_scenarios(plan, 0)
    n_rec = max(int(round(sc.duration_s / sc.dt_s)) // sc.record_every + 1 for sc in scs)
    batch = 1 if plan.tracking else plan.kernel_batch
    task = 8 * n_rec * (batch * 6 + 40)
    table = 8 * plan.n_cases * len(columns_of(plan))
    trajs = (
        8 * plan.n_cases * (-(-n_rec // plan.settings.downsample)) * 6
        if plan.settings.keep_trajectories
        else 0
    )
    per_case = seconds = None
    k = min(PILOT_CASES, len(scs) - 1)
    if pilot and cases_to_run > 0 and k >= 1:
        run = _run_tracking if plan.tracking else _run_open_loop
        run(plan, scs[:1], False)
        t0 = time.perf_counter()
        run(plan, scs[1 : 1 + k], False)
        per_case = (time.perf_counter() - t0) / k
        seconds = per_case * cases_to_run / max(1, parallel)
    n_pilot = k if per_case else 0
    return Estimate(cases_to_run, task, table, trajs, n_pilot, per_case, seconds, parallel)


def check_estimate(est: Estimate) -> None:
    """Refuse a sweep whose table (and kept trajectories) or one task's arrays would not fit
    the memory limit (:mod:`mecanum.limits`), before anything is written."""
    from ..limits import check_memory

    check_memory(
        est.table_bytes + est.trajectory_bytes,
        "sweep",
        f"{est.cases_to_run} cases to run",
        "the results table" + (" and the kept trajectories" if est.trajectory_bytes else ""),
        "fewer cases" + (", a larger downsample" if est.trajectory_bytes else ""),
    )
    check_memory(
        est.task_memory_bytes,
        "duration_s",
        "per case",
        "the recorded states of one kernel call",
        "a shorter run, a larger dt_s or record_every, or a smaller kernel_batch",
    )
