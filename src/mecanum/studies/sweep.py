"""``mecanum study sweep``: the paper's straight run with K and F0 sampled, a preset of the
general sweep (:mod:`mecanum.sweeps`, ``mecanum sweep``).

A :class:`SweepSpec` is written as a scenario with a ``[sweep]`` table (:meth:`SweepSpec.
scenario`) and run by :func:`mecanum.sweeps.run_scenario_sweep`: the same chunks, seeds,
atomic files, resume and Dask runners as every sweep. Two kinds:

* ``monte-carlo``: the rolling coefficients K and F0 drawn (``method = "random"``) from
  normal distributions truncated at 0 (mean: the first surface's value; standard error:
  e.g. an identification's), for one roller angle, surface and torque;
* ``grid``: every roller angle x surface x torque (equal on the four wheels), the torque
  varying fastest.

Each case is the paper's straight run (section 3): equal torques from rest for
``duration_s``, every 10th step recorded when that divides the run. Beside the summary
quantities of every sweep, each row carries the closed-form columns of the straight run
(``extra_outputs = ["straight_closed_form"]``, :mod:`mecanum.sweeps.derived`): the wheel
torque, v*, tau, tau ln 3 and the run's time to 2/3 of v*.

Files (in OUT): ``results.csv``, ``results.parquet``, ``summary.json``, the figure
``outputs_vs_parameters.png``, ``manifest.json`` and ``chunks/`` (see docs/sweeps.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..dynamics.registry import get_model
from ..errors import UserInputError
from ..parallel import ProgressFn

KINDS = ("monte-carlo", "grid")

#: The straight run keeps every 10th step when that divides it (our choice: 1 ms -> 10 ms
#: samples, fine enough for the time to 2/3 of v*, a tenth of the memory).
RECORD_EVERY = 10


@dataclass(frozen=True)
class SweepSpec:
    """What a study sweep computes (SI units; angles in degrees, user-facing).

    Attributes:
        kind: "monte-carlo" or "grid".
        surfaces: surface names, presets or entries of ``library`` (grid: all; Monte Carlo:
            the first gives the mean K, F0 and the adhesion).
        library: a surface library TOML (as ``mecanum identify`` writes), or None.
        angles_deg: roller angles (grid: all; Monte Carlo: the first).
        torques_Nm: wheel torques, equal on the four wheels (grid: all; MC: the first).
        n_samples: Monte Carlo draws.
        K_std_s_per_m, F0_std: standard errors of K [s/m] and F0 [-] (Monte Carlo).
        seed: root seed.
        chunk_size: cases per chunk (and per task).
        duration_s, dt_s: each run [s].
        model: a name of :data:`mecanum.dynamics.MODELS`.
    """

    kind: str = "monte-carlo"
    surfaces: tuple[str, ...] = ("concrete",)
    library: str | None = None
    angles_deg: tuple[float, ...] = (45.0,)
    torques_Nm: tuple[float, ...] = (0.1,)
    n_samples: int = 256
    K_std_s_per_m: float = 0.0
    F0_std: float = 0.0
    seed: int = 0
    chunk_size: int = 32
    duration_s: float = 25.0
    dt_s: float = 1e-3
    model: str = "exact"

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise UserInputError("--kind", self.kind, f"one of {KINDS}")
        if not self.surfaces or not all(isinstance(s, str) for s in self.surfaces):
            raise UserInputError("--surface", self.surfaces, "at least one surface name")
        get_model(self.model, "--model")
        if isinstance(self.chunk_size, bool) or not isinstance(self.chunk_size, int):
            raise UserInputError("--chunk-size", self.chunk_size, "an integer >= 1")
        if self.chunk_size < 1:
            raise UserInputError("--chunk-size", self.chunk_size, "an integer >= 1")
        if self.kind == "monte-carlo":
            if not isinstance(self.n_samples, int) or self.n_samples < 1:
                raise UserInputError("--samples", self.n_samples, "an integer >= 1")
            for name, v in (("--k-std", self.K_std_s_per_m), ("--f0-std", self.F0_std)):
                if not (math.isfinite(v) and v >= 0):
                    raise UserInputError(name, v, "a finite number >= 0")
        for t in self.torques_Nm:
            if not math.isfinite(t):
                raise UserInputError("--torques", t, "finite torques [N m]")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise UserInputError("--seed", self.seed, "an integer >= 0")

    @property
    def n_cases(self) -> int:
        """Number of cases."""
        if self.kind == "monte-carlo":
            return self.n_samples
        return len(self.angles_deg) * len(self.surfaces) * len(self.torques_Nm)

    def _surface_table(self, name: str) -> dict[str, Any]:
        table: dict[str, Any] = {"preset": name}
        if self.library is not None:
            table["library"] = str(Path(self.library).resolve())
        return table

    def scenario(self) -> dict[str, Any]:
        """The scenario (with its ``[sweep]`` table) of this study sweep, as parsed TOML:
        what ``mecanum sweep`` would read from a file."""
        n_steps = round(self.duration_s / self.dt_s)
        base: dict[str, Any] = {
            "model": self.model,
            "duration_s": self.duration_s,
            "dt_s": self.dt_s,
            "record_every": RECORD_EVERY if n_steps % RECORD_EVERY == 0 else 1,
            "vehicle": {"preset": "paper-table-1", "roller_angle_deg": self.angles_deg[0]},
            "surface": self._surface_table(self.surfaces[0]),
            "drive": {"torques_Nm": [self.torques_Nm[0]] * 4},
        }
        sweep: dict[str, Any] = {
            "seed": self.seed,
            "chunk_size": self.chunk_size,
            "extra_outputs": ["straight_closed_form"],
        }
        if self.kind == "grid":
            sweep["method"] = "grid"
            sweep["vary"] = {
                "vehicle.roller_angle_deg": [float(a) for a in self.angles_deg],
                "surface.preset": list(self.surfaces),
                "drive.torques_Nm": [[float(t)] * 4 for t in self.torques_Nm],
            }
        else:
            surf = self._mean_surface()
            sweep["method"] = "random"
            sweep["samples"] = self.n_samples
            sweep["vary"] = {
                "surface.rolling_K_s_per_m": _truncated_normal(
                    surf.rolling_K_s_per_m, self.K_std_s_per_m
                ),
                "surface.rolling_F0": _truncated_normal(surf.rolling_F0, self.F0_std),
            }
        return {**base, "sweep": sweep}

    def _mean_surface(self):
        from ..config import Scenario, parse_scenario

        sc = parse_scenario({"surface": self._surface_table(self.surfaces[0])}, Scenario)
        return sc.build_surface()

    def plan(self):
        """The :class:`mecanum.sweeps.SweepPlan` of :meth:`scenario` (validated)."""
        from ..sweeps import build_plan

        check_sweep_size(self)
        return build_plan(self.scenario(), where="study sweep")


def _truncated_normal(mean: float, std: float) -> Any:
    """A normal of ``mean`` and ``std`` truncated at 0 (K and F0 are >= 0), or the mean
    alone if ``std`` is 0."""
    if std == 0:
        return [float(mean)]
    return {"dist": "truncnormal", "mean": float(mean), "std": float(std), "low": 0.0}


def check_sweep_size(spec: SweepSpec) -> None:
    """Refuse a study sweep whose table or kernel batches would not fit in memory
    (:mod:`mecanum.limits`), naming the command's options, before anything is built."""
    from ..limits import (
        BYTES_PER_BATCH_ROW,
        BYTES_PER_SWEEP_CASE,
        check_memory,
        recorded_rows,
    )
    from ..sweeps.schema import MAX_CASES

    n = spec.n_cases
    field = "--samples" if spec.kind == "monte-carlo" else "the grid"
    if n > MAX_CASES:
        raise UserInputError(field, n, f"at most {MAX_CASES:,} cases")
    check_memory(n * BYTES_PER_SWEEP_CASE, field, n, f"{n:,} cases", "fewer cases")
    rows = recorded_rows(spec.duration_s, spec.dt_s, RECORD_EVERY) * min(spec.chunk_size, 256)
    check_memory(
        rows * BYTES_PER_BATCH_ROW,
        "--duration",
        spec.duration_s,
        f"{rows:,.0f} recorded samples per batch",
        "a shorter run, a larger --dt or a smaller --chunk-size",
    )


def run_sweep(
    spec: SweepSpec,
    out_dir: str | Path,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: ProgressFn | Any | None = None,
    restart: bool = False,
    processes: bool = False,
    figures: bool = True,
    pilot: bool = False,
    say=None,
    _stop_after: int | None = None,
):
    """Run (or resume) the study sweep ``spec`` into ``out_dir`` with
    :func:`mecanum.sweeps.run_scenario_sweep` (its arguments; local workers are threads
    unless ``processes``); returns its :class:`~mecanum.sweeps.SweepOutcome`."""
    from ..sweeps import run_scenario_sweep

    return run_scenario_sweep(
        spec.plan(),
        out_dir,
        workers=workers,
        scheduler=scheduler,
        progress=progress,
        restart=restart,
        processes=processes,
        pilot=pilot,
        say=say,
        figures=figures,
        _stop_after=_stop_after,
    )
