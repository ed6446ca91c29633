"""Tuned controllers against the paper's: the comparison table and figure of the report.

Three controllers on the Fig. 13 scenario (the paper's vehicle on concrete, sinusoid
A = 0.5 m, lambda = 5 m): the paper's fuzzy controller (our reconstruction, settings derived
from the vehicle), the fuzzy controller tuned by :func:`mecanum.tracking.tune` (same 15
rules, tuned breakpoints, universes and output scale, plus a tuned integral term: fuzzy
PD + I) and the PID tuned the same way; in three cases: the sinusoid (RMS cross-track error
after the first wavelength), an offset start (0.3 m left of the path; RMS over the run) and
a sideways torque disturbance (RMS after it starts), as in the tuning objective
(:mod:`mecanum.tracking.robust_tuning`).

The tuned controllers of the report are shipped in the package data
(``mecanum/data/tuned_fuzzy_fig13.toml``, ``tuned_pid_fig13.toml``) so that ``mecanum
reproduce`` does not spend minutes tuning; they were made by this module's
:func:`regenerate_shipped` (``python -m mecanum.studies.tuning_study [OUT_DIR] [KIND
...]``: CMA-ES, 500 evaluations, seed 0, 4 plants; kinds fuzzy and pid by default), and
:func:`tuning_comparison` can tune afresh instead (``budget=...``).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..tracking import TrackingScenario, TrackingWarning, load_tracking_scenario, track
from ..tracking import robust_tuning as rt

#: Shipped tuned controllers (package data), by kind.
SHIPPED = {"fuzzy": "tuned_fuzzy_fig13.toml", "pid": "tuned_pid_fig13.toml"}
#: How the shipped files were made (regenerate_shipped's defaults).
SHIPPED_BUDGET, SHIPPED_SEED, SHIPPED_PLANTS = 500, 0, 4
LABELS = ("paper fuzzy", "tuned fuzzy", "tuned PID")
CASE_TITLES = {
    "sinusoid": "Fig. 13 sinusoid (after 1st wavelength)",
    "offset": f"offset start {rt.OFFSET_M} m (whole run)",
    "disturbance": "torque disturbance (after its start)",
}


def _data(name: str) -> Path:
    return Path(str(resources.files("mecanum") / "data" / name))


def fig13_scenario() -> TrackingScenario:
    """The Fig. 13 tracking scenario shipped with the package."""
    return load_tracking_scenario(_data("track_sinusoid.toml"))


@dataclass
class TuningComparison:
    """Result of :func:`tuning_comparison`: ``table`` (one row per case and controller:
    rms_mm, max_mm, saturated_fraction, chatter, valid), the runs ``results[(case, label)]``
    (:class:`mecanum.tracking.TrackingResult`), and ``source`` (where the tuned controllers
    came from)."""

    table: pd.DataFrame
    results: dict[tuple[str, str], Any] = field(repr=False)
    source: str

    def ratio(self, case: str, a: str = "tuned fuzzy", b: str = "tuned PID") -> float:
        """RMS of controller ``a`` over that of ``b`` in ``case`` [-]."""
        t = self.table.set_index(["case", "controller"])["rms_mm"]
        return float(t[(case, a)] / t[(case, b)])


def _run_case(sc: TrackingScenario, ctrl, case: str, engine: str = "compiled"):
    path = sc.build_reference()
    init = sc.tracking_initial_state(path)
    duration, dist = sc.duration_s, None
    if case == "offset":
        _, _, p0 = path.start_pose()
        init = init + np.array(
            [-rt.OFFSET_M * math.sin(p0), rt.OFFSET_M * math.cos(p0), 0, 0, 0, 0]
        )
        duration = rt.OFFSET_DURATION_S
    elif case == "disturbance":
        duration = rt.DISTURBANCE_DURATION_S
        dist = rt.disturbance_for(ctrl, duration)
    with warnings.catch_warnings():  # saturation is expected (0.3 m offset); in the table
        warnings.simplefilter("ignore", TrackingWarning)
        res = _track(sc, path, ctrl, dist, duration, init, engine)
    return _row(sc, path, ctrl, case, dist, res), res


def _track(sc, path, ctrl, dist, duration, init, engine="compiled"):
    return track(
        sc.build_vehicle(),
        sc.build_surface(),
        path,
        replace(ctrl, disturbance=dist),
        duration,
        sc.dt_s,
        initial=init,
        model=sc.model,
        engine=engine,
        **sc.model_options(),
    )


def _row(sc, path, ctrl, case, dist, res) -> dict:
    if case == "sinusoid":
        keep = res.arc_length >= path.settle_arc_length_m
    elif case == "disturbance":
        keep = res.trajectory.t >= dist.start_s
    else:
        keep = np.ones(res.cross_track.size, dtype=bool)
    e = res.cross_track[keep]
    every = max(1, int(round(ctrl.control_period_s / sc.dt_s)))
    row = {
        "case": case,
        "rms_mm": 1e3 * float(np.sqrt(np.mean(e**2))) if res.valid else math.nan,
        "max_mm": 1e3 * float(np.max(np.abs(e))) if res.valid else math.nan,
        "saturated_fraction": res.metrics["saturated_fraction"],
        "chatter": rt.chatter(res.trajectory.torques[::every], ctrl),
        "valid": res.valid,
    }
    return row


def load_shipped(sc: TrackingScenario | None = None) -> dict[str, Any]:
    """The shipped tuned controllers {"fuzzy", "pid"} as :class:`TrackingController` on
    the scenario (default: Fig. 13)."""
    sc = sc or fig13_scenario()
    return {k: sc.with_controller_file(_data(f)).build_controller(k) for k, f in SHIPPED.items()}


def tuning_comparison(
    scenario: TrackingScenario | str | Path | None = None,
    *,
    budget: int | None = None,
    seed: int = 0,
    n_plants: int = 4,
    engine: str = "compiled",
) -> TuningComparison:
    """Paper fuzzy, tuned fuzzy and tuned PID on the sinusoid, an offset start and a torque
    disturbance. ``budget`` None: the shipped tuned controllers (Fig. 13 scenario); else
    both are tuned now with :func:`mecanum.tracking.tune` (``budget`` evaluations each).
    ``engine``: how the comparison runs are integrated (:func:`mecanum.tracking.track`;
    "simulate" and "auto" give the same numbers without compiling the closed loop)."""
    if scenario is None:
        sc = fig13_scenario()
    elif isinstance(scenario, TrackingScenario):
        sc = scenario
    else:
        sc = load_tracking_scenario(scenario)
    if budget is None:
        tuned = load_shipped(sc)
        source = (
            f"shipped tuned controllers (package data {', '.join(SHIPPED.values())}; CMA-ES, "
            f"{SHIPPED_BUDGET} evaluations, seed {SHIPPED_SEED}, {SHIPPED_PLANTS} plants)"
        )
    else:
        tuned = {
            k: rt.tune(sc, k, budget=budget, seed=seed, n_plants=n_plants).controller
            for k in ("fuzzy", "pid")
        }
        source = f"tuned now (CMA-ES, {budget} evaluations each, seed {seed}, {n_plants} plants)"
    ctrls = dict(zip(LABELS, (sc.build_controller("fuzzy"), tuned["fuzzy"], tuned["pid"])))
    rows, results = [], {}
    for case in rt.CASES:
        for label, ctrl in ctrls.items():
            row, res = _run_case(sc, ctrl, case, engine)
            rows.append({"controller": label, **row})
            results[(case, label)] = res
    table = pd.DataFrame(rows)[
        ["case", "controller", "rms_mm", "max_mm", "saturated_fraction", "chatter", "valid"]
    ]
    return TuningComparison(table, results, source)


def plot_comparison(comp: TuningComparison):
    """Bars of the RMS cross-track error [mm] per case and controller (log scale) and the
    error of the disturbance case over time."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4.2), layout="constrained")
    ax, ax2 = fig.subplots(1, 2, width_ratios=(1.1, 1))
    t = comp.table
    w = 0.26
    x = np.arange(len(rt.CASES))
    for k, label in enumerate(LABELS):
        vals = [float(t[(t.case == c) & (t.controller == label)].rms_mm.iloc[0]) for c in rt.CASES]
        ax.bar(x + (k - 1) * w, vals, w, label=label)
    ax.set_yscale("log")
    ax.set_xticks(x, [CASE_TITLES[c].split(" (")[0] for c in rt.CASES])
    ax.set_ylabel("RMS cross-track error [mm]")
    ax.set_title("Paper vs tuned controllers (paper vehicle, concrete)")
    ax.legend(loc="upper left", fontsize=8)
    for label in LABELS:
        r = comp.results[("disturbance", label)]
        ax2.plot(r.trajectory.t, 1e3 * r.cross_track, label=label)
    start = rt.DISTURBANCE_START_SHARE * rt.DISTURBANCE_DURATION_S
    ax2.axvline(start, color="k", ls=":", lw=1, label="disturbance on")
    ax2.set_xlabel("time [s]")
    ax2.set_ylabel("cross-track error [mm]")
    ax2.set_title("Sideways torque disturbance on the sinusoid")
    ax2.set_ylim(-3, 3)
    ax2.legend(loc="upper left", fontsize=8)
    return fig


#: The report section's title and anchor (:func:`section`, :func:`skipped_section`).
SECTION = ("Tuned controllers (our addition, not in the paper)", "tuning")


def skipped_section(report: Any) -> None:
    """The section in quick mode: a line saying it was skipped, and how to get it."""
    report.section(*SECTION).text(
        "Skipped in quick mode: the paper's fuzzy controller against its CMA-ES tuned "
        "version (fuzzy PD + I) and a tuned PID. Run mecanum reproduce without --quick "
        "for it."
    )


def section(
    report: Any, folder: Path, quick: bool = False, engine: str | None = None
) -> TuningComparison:
    """Add the comparison to a :class:`mecanum.report.Report` (its own section), writing
    ``folder``/tuning_comparison.csv and tuning_comparison.png. Uses the shipped tuned
    controllers in both modes (tuning them takes minutes; the section says so). ``engine``
    (:func:`mecanum.tracking.track`; default "compiled", in quick mode "auto")."""
    from ..io import atomic_write_text
    from ..plots import save

    # quick mode: the compiled loop only if it is compiled already, else simulate(): the
    # same numbers (bitwise; tests) without compiling the closed loop on a cold cache
    comp = tuning_comparison(engine=engine or ("auto" if quick else "compiled"))
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    atomic_write_text(
        folder / "tuning_comparison.csv", comp.table.to_csv(index=False, float_format="%.6g")
    )
    save(plot_comparison(comp), folder / "tuning_comparison.png")
    sec = report.section(*SECTION)
    sec.text(
        "The paper's fuzzy controller against the same controller with its membership "
        "breakpoints, universes and output scale tuned by CMA-ES (mecanum tune), with an added, "
        "tuned integral term (fuzzy PD + I), and a PID "
        "tuned the same way; the objective is robust: the sinusoid, an offset start and a "
        "sideways torque disturbance, on the nominal and on perturbed vehicles and floors, "
        "with a penalty on chattering torques. Source of the tuned controllers: "
        f"{comp.source}. Chatter: RMS torque change per control period over the limit."
    )
    sec.figure(
        folder / "tuning_comparison.png",
        "RMS cross-track error [mm] of the three controllers in the three cases (left) and "
        "the cross-track error [mm] under the torque disturbance (right).",
    )
    sec.table(comp.table, "Paper fuzzy, tuned fuzzy, tuned PID", "tuning-comparison", digits=3)
    sec.files([f"{folder.name}/tuning_comparison.csv"], "Full table (CSV) beside this report:")
    return comp


def regenerate_shipped(
    out_dir: str | Path | None = None,
    budget: int = SHIPPED_BUDGET,
    seed: int = SHIPPED_SEED,
    n_plants: int = SHIPPED_PLANTS,
    kinds: tuple[str, ...] = ("fuzzy", "pid"),
) -> dict[str, Path]:
    """Tune the controllers ``kinds`` (default both) on the Fig. 13 scenario and write the
    shipped TOML files (into the package data, or ``out_dir``); this is how the shipped files
    were made."""
    from ..io import atomic_write_text

    sc = fig13_scenario()
    where = Path(out_dir) if out_dir is not None else _data("")
    paths = {}
    for kind in kinds:
        name = SHIPPED[kind]
        res = rt.tune(sc, kind, budget=budget, seed=seed, n_plants=n_plants)
        paths[kind] = atomic_write_text(where / name, res.to_toml())
        print(f"{kind}: score {res.start_score:.4g} -> {res.score:.4g} in {res.wall_time_s:.0f} s")
    return paths


if __name__ == "__main__":  # python -m mecanum.studies.tuning_study [OUT_DIR] [KIND ...]
    import sys

    out = sys.argv[1] if len(sys.argv) > 1 and sys.argv[1] not in SHIPPED else None
    kinds = tuple(a for a in sys.argv[1:] if a in SHIPPED) or tuple(SHIPPED)
    regenerate_shipped(out, kinds=kinds)
