"""The validation study: every manoeuvre in MuJoCo (each contact setting), ``exact`` and
``slip``; steady twists, ratios, calibration, files and figures (``mecanum validate
mujoco``).

Outputs in the output directory: ``validation.json`` (schema in docs/validation.md),
``validation.csv`` (one row per manoeuvre and contact setting), ``series/*.csv`` (time
series t_s, vx_m_s, vy_m_s, omega_rad_s, X_m, Y_m, psi_rad, one file per manoeuvre and model),
``speeds.png`` (speed traces side by side), ``ratios.png`` (MuJoCo / exact ratios and the
calibrated models' errors), and ``model.xml`` (the MJCF of the first manoeuvre's
vehicle at the primary contact setting, for MuJoCo's viewer).
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..io import atomic_write_json, atomic_write_text, staged_output_dir
from ..surface import Surface
from ..vehicle import Vehicle
from . import calibrate as cal
from .manoeuvres import (
    errors,
    exact_steady,
    manoeuvre_set,
    ratios,
    restarts,
    run_duration,
)
from .manoeuvres import steady_from_series as steady_of
from .mjcf import CONTACT_SETTINGS, ContactSettings, RollerDesign, build_mjcf, import_mujoco

#: Manoeuvres the calibration fits (the rest are held out): forward, lateral and rotation
#: at the middle roller angle (our choice, after the issue's three-manoeuvre fit).
FIT_NAMES = ("forward", "lateral", "rotation")

#: The contact setting the calibrated defaults come from (docs/validation.md: it is the
#: one nearer the reduced models' rigid contact).
PRIMARY_CONTACT = "stiff"


@dataclass(frozen=True)
class _Job:
    vehicle: Vehicle
    surface: Surface
    design: RollerDesign
    contact: ContactSettings
    torques: tuple[float, ...]
    duration_s: float
    initial: tuple[float, float, float]
    restart_s: tuple[float, ...]


def _run_job(job: _Job) -> dict[str, Any]:
    from .engine import run_engine

    model = build_mjcf(job.vehicle, job.surface, job.design, job.contact)
    r = run_engine(model, job.torques, job.duration_s, job.initial, restart_s=job.restart_s)
    return {"t": r.t, "twist": r.twist, "pose": r.pose, "wall_s": r.wall_s}


def _series_frame(t: np.ndarray, twist: np.ndarray, pose: np.ndarray | None) -> pd.DataFrame:
    from .. import columns as C

    cols = {C.T: t, **{n: twist[:, j] for j, n in enumerate(C.TWIST)}}
    if pose is not None:
        cols.update({n: pose[:, j] for j, n in enumerate(C.POSE)})
    return pd.DataFrame(cols)


def _pose_of(t: np.ndarray, twist: np.ndarray) -> np.ndarray:
    from ..kinematics import integrate_pose

    return integrate_pose(t, twist)


def run_validation(
    out: str | Path,
    base: Vehicle,
    surface: Surface,
    angles_deg: Sequence[float] = (30.0, 45.0, 60.0),
    contacts: Sequence[str] = ("stiff", "default"),
    quick: bool = False,
    workers: int = 2,
    progress: Callable[[str], None] | None = None,
    design: RollerDesign | None = None,
    run_length: dict[str, float] | None = None,
    curved: bool = True,
) -> dict[str, Any]:
    """Run the whole validation and write its files into ``out`` (module docstring).

    ``quick``: only the first angle's forward, lateral and rotation plus the curved run,
    15 spheres per roller and runs of three time constants (6..12 s); for CI and smoke
    tests, not for numbers. ``design`` and ``run_length`` (keywords of
    :func:`.manoeuvres.run_duration`) override the roller design and the run lengths;
    ``curved=False`` leaves out the curved run with mixed roller angles (full set only).
    """
    mujoco = import_mujoco()
    say = progress or (lambda s: None)
    if design is None:
        design = RollerDesign(spheres_per_roller=15) if quick else RollerDesign()
    if quick:
        mans = manoeuvre_set(angles_deg[:1], names=FIT_NAMES, curved=True)
        length = {"factor": 3.0, "lo": 6.0, "hi": 12.0}
    else:
        mans = manoeuvre_set(angles_deg, curved=curved)
        length = {}
    length.update(run_length or {})
    mid = sorted(angles_deg)[len(angles_deg) // 2] if not quick else angles_deg[0]
    fit_labels = [m.label for m in mans if m.name in FIT_NAMES and m.roller_angles_deg[0] == mid]
    if not quick:
        fit_labels = [lb for lb in fit_labels if not lb.startswith("curved")]
    settings = [CONTACT_SETTINGS[c] for c in contacts]

    for man in mans:  # a geometry MuJoCo cannot have fails here, before any work
        build_mjcf(man.vehicle(base), surface, design, settings[0])

    # --- warm starts and run lengths from the exact model -------------------------------
    say("exact model")
    plan = []
    for man in mans:
        veh = man.vehicle(base)
        nu0, tau = exact_steady(veh, surface, man.torques_Nm)
        plan.append((man, veh, nu0, tau, run_duration(tau, **length)))

    # --- MuJoCo, in parallel threads ----------------------------------------------------
    jobs = [
        (
            c.name,
            man.label,
            _Job(veh, surface, design, c, man.torques_Nm, dur, tuple(nu0), restarts(dur)),
        )
        for c in settings
        for man, veh, nu0, _tau, dur in plan
    ]
    say(f"MuJoCo: {len(jobs)} runs on {workers} threads")
    results: dict[tuple[str, str], dict[str, Any]] = {}
    t_mj = time.perf_counter()
    if workers > 1:
        # threads: MuJoCo's bindings release the GIL inside mj_step
        with cf.ThreadPoolExecutor(max_workers=workers) as pool:
            futs = {pool.submit(_run_job, j): (c, lb) for c, lb, j in jobs}
            for f in cf.as_completed(futs):
                results[futs[f]] = f.result()
    else:
        for c, lb, j in jobs:
            results[(c, lb)] = _run_job(j)
    mj_elapsed = time.perf_counter() - t_mj

    # --- exact and slip over the same runs, timed ------------------------------------------
    from .. import simulate

    have_slip = cal.slip_available()
    say("exact" + (" and slip" if have_slip else "") + " runs")
    reduced: dict[str, dict[str, dict[str, Any]]] = {"exact": {}, "slip": {}}
    wall_exact = 0.0
    sim_time = 0.0
    for man, veh, nu0, _tau, dur in plan:
        s0 = np.concatenate([np.zeros(3), nu0])
        simulate(veh, surface, list(man.torques_Nm), 0.01, 1e-3, initial=s0)  # compiled
        t0 = time.perf_counter()
        tr = simulate(veh, surface, list(man.torques_Nm), dur, 1e-3, initial=s0, record_every=10)
        wall_exact += time.perf_counter() - t0
        sim_time += dur
        reduced["exact"][man.label] = {"t": tr.t, "twist": tr.twist, "pose": tr.pose}
        if have_slip:
            t, tw = cal.slip_twist(veh, surface, man.torques_Nm, nu0, dur)
            reduced["slip"][man.label] = {"t": t, "twist": tw, "pose": _pose_of(t, tw)}
    wall_mj_primary = sum(
        results[(c.name, m.label)]["wall_s"] for c in settings[:1] for m, *_ in plan
    )

    # --- steady twists ---------------------------------------------------------------------
    steady_mj = {
        key: steady_of(r["t"], r["twist"]) for key, r in results.items()
    }  # (contact, label)
    steady_red = {
        (mname, lb): steady_of(r["t"], r["twist"])
        for mname, runs in reduced.items()
        for lb, r in runs.items()
    }

    # --- calibration per contact setting ----------------------------------------------------
    say("calibration")
    calibrations: dict[str, dict[str, cal.CalibrationResult]] = {}
    for c in settings:
        targets = {m.label: steady_mj[(c.name, m.label)].twist for m, *_ in plan}
        res = {
            "efficiency": cal.calibrate(
                cal.efficiency_model(base, surface),
                mans,
                targets,
                fit_labels,
                [1.0],
                ([0.05], [1.5]),
                ["drive_efficiency"],
                name="exact x efficiency",
            ),
            "rolling": cal.calibrate(
                cal.rolling_model(base, surface),
                mans,
                targets,
                fit_labels,
                [surface.rolling_K_s_per_m, surface.rolling_F0],
                ([1e-4, 0.0], [1.0, 0.5]),
                ["rolling_K_s_per_m", "rolling_F0"],
                name="exact, effective rolling resistance",
            ),
        }
        if have_slip:
            res["slip"] = cal.calibrate(
                cal.slip_model(base, surface),
                mans,
                targets,
                fit_labels,
                list(cal.SLIP_X0),
                cal.SLIP_BOUNDS,
                list(cal.SLIP_PARAMETERS),
                name="slip, roller losses",
            )
        calibrations[c.name] = res

    # --- files -----------------------------------------------------------------------------
    say("writing")
    primary = settings[0].name
    rows = []
    entries = []
    with staged_output_dir(out) as stage:
        (stage / "series").mkdir()
        for man, _veh, _nu0, tau, dur in plan:
            lb = man.label
            fname = lb.replace("@", "_at_")
            files = {}
            for c in settings:
                r = results[(c.name, lb)]
                f = f"series/{fname}_mujoco_{c.name}.csv"
                atomic_write_text(
                    stage / f, _series_frame(r["t"], r["twist"], r["pose"]).to_csv(index=False)
                )
                files[c.name] = f
            for mname, runs in reduced.items():
                if lb in runs:
                    f = f"series/{fname}_{mname}.csv"
                    r = runs[lb]
                    atomic_write_text(
                        stage / f,
                        _series_frame(r["t"], r["twist"], r["pose"]).to_csv(index=False),
                    )
                    files[mname] = f
            ex = steady_red[("exact", lb)]
            sl = steady_red.get(("slip", lb))
            held_out = lb not in fit_labels
            entry: dict[str, Any] = {
                "name": man.name,
                "label": lb,
                "roller_angle_deg": man.roller_angle_deg,
                "torques_Nm": list(man.torques_Nm),
                "held_out": held_out,
                "duration_s": dur,
                "exact_time_constant_s": tau,
                "mujoco": {**steady_mj[(primary, lb)].describe(), "series": files[primary]},
                "mujoco_by_contact": {
                    c.name: {**steady_mj[(c.name, lb)].describe(), "series": files[c.name]}
                    for c in settings
                },
                "exact": {**ex.describe(), "series": files["exact"]},
                "slip": None if sl is None else {**sl.describe(), "series": files["slip"]},
                "ratio_mujoco_vs_exact": ratios(ex.twist, steady_mj[(primary, lb)].twist),
                "rel_error_exact": errors(ex.twist, steady_mj[(primary, lb)].twist)["max"],
                "rel_error_slip_uncalibrated": (
                    None if sl is None else errors(sl.twist, steady_mj[(primary, lb)].twist)["max"]
                ),
                "rel_error_slip": (
                    calibrations[primary]["slip"].errors[lb]["max"] if have_slip else None
                ),
                "rel_error_calibrated": {
                    name: r.errors[lb]["max"] for name, r in calibrations[primary].items()
                },
            }
            entries.append(entry)
            for c in settings:
                smj = steady_mj[(c.name, lb)]
                rat = ratios(ex.twist, smj.twist)
                row = {
                    "manoeuvre": lb,
                    "name": man.name,
                    "roller_angle_deg": man.roller_angle_deg
                    if not isinstance(man.roller_angle_deg, list)
                    else "/".join(f"{a:g}" for a in man.roller_angle_deg),
                    "contact": c.name,
                    "held_out": held_out,
                    "mujoco_vx_m_s": smj.twist[0],
                    "mujoco_vy_m_s": smj.twist[1],
                    "mujoco_omega_rad_s": smj.twist[2],
                    "mujoco_direction_deg": smj.direction_deg,
                    "mujoco_settled": smj.settled,
                    "exact_vx_m_s": ex.twist[0],
                    "exact_vy_m_s": ex.twist[1],
                    "exact_omega_rad_s": ex.twist[2],
                    "exact_direction_deg": ex.direction_deg,
                    "ratio_speed": rat["speed"],
                    "ratio_yaw_rate": rat["yaw_rate"],
                }
                for name, r in calibrations[c.name].items():
                    row[f"rel_error_{name}"] = r.errors[lb]["max"]
                rows.append(row)
        atomic_write_text(stage / "validation.csv", pd.DataFrame(rows).to_csv(index=False))
        first = plan[0][1] if plan[0][0].name != "curved" else base
        atomic_write_text(stage / "model.xml", build_mjcf(first, surface, design, settings[0]).xml)
        speed_ratio = (wall_mj_primary / sim_time) / (wall_exact / sim_time)
        cal_json = {
            c: {name: r.describe() for name, r in res.items()} for c, res in calibrations.items()
        }
        held = [e["rel_error_slip"] for e in entries if e["held_out"]]
        doc = {
            "mujoco_version": mujoco.__version__,
            "vehicle": base.describe(),
            "surface": surface.describe(),
            "roller_design": {
                "count": design.count,
                "length_m": design.length_m,
                "spheres_per_roller": design.spheres_per_roller,
                "axis_distance_fraction": design.axis_distance_fraction,
                "roller_mass_fraction": design.roller_mass_fraction,
            },
            "contact": [c.describe() for c in settings],
            "primary_contact": primary,
            "quick": quick,
            "slip_available": have_slip,
            "fit": fit_labels,
            "manoeuvres": entries,
            "calibration": cal_json,
            "max_rel_error_held_out": (
                max(v for v in held if v is not None) if have_slip and held else None
            ),
            "max_rel_error_held_out_by_model": {
                c: {name: r.max_error(True) for name, r in res.items()}
                for c, res in calibrations.items()
            },
            "speed_ratio_reduced_vs_mujoco": speed_ratio,
            "timing": {
                "simulated_s": sim_time,
                "exact_wall_s": wall_exact,
                "mujoco_wall_s_primary": wall_mj_primary,
                "mujoco_elapsed_s_all": mj_elapsed,
            },
        }
        atomic_write_json(stage / "validation.json", doc)
        _figures(stage, plan, settings, results, reduced, entries, calibrations[primary])
    return doc


def _figures(stage, plan, settings, results, reduced, entries, cals) -> None:
    from matplotlib.figure import Figure

    n = len(plan)
    ncol = 4 if n > 6 else min(n, 3)
    nrow = math.ceil(n / ncol)
    fig = Figure(figsize=(4.0 * ncol, 2.9 * nrow + 0.8), layout="constrained")
    axes = fig.subplots(nrow, ncol, squeeze=False).ravel()
    handles = {}
    for ax, (man, *_rest) in zip(axes, plan):
        lb = man.label
        turn = man.name == "rotation"
        sig = (lambda tw: tw[:, 2]) if turn else (lambda tw: np.hypot(tw[:, 0], tw[:, 1]))
        for k, c in enumerate(settings):
            r = results[(c.name, lb)]
            (h,) = ax.plot(r["t"], sig(r["twist"]), color=f"C{k}", lw=0.9)
            handles[f"MuJoCo ({c.name} contact)"] = h
        for mname, style in (("exact", "k--"), ("slip", "C3:")):
            if lb in reduced[mname]:
                r = reduced[mname][lb]
                (h,) = ax.plot(r["t"], sig(r["twist"]), style, lw=1.2)
                handles[f"{mname} (uncalibrated)" if mname == "slip" else mname] = h
        ax.set_title(lb, fontsize=9)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("yaw rate [rad/s]" if turn else "speed [m/s]")
        ax.grid(True, alpha=0.3)
    for ax in axes[n:]:
        ax.set_visible(False)
    fig.suptitle("Steady-state approach from the exact model's steady twist")
    fig.legend(list(handles.values()), list(handles), loc="outside lower center", ncol=4)
    fig.savefig(stage / "speeds.png", dpi=110)

    labels = [e["label"] for e in entries]
    x = np.arange(len(labels))
    fig = Figure(figsize=(max(8.0, 0.7 * len(labels)), 7.5), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    w = 0.8 / max(1, len(settings))
    for k, c in enumerate(settings):
        vals = []
        for e in entries:
            rat = e["mujoco_by_contact"][c.name]
            ex = e["exact"]
            is_turn = e["name"] == "rotation"
            num = abs(rat["omega_rad_s"]) if is_turn else rat["speed_m_s"]
            den = abs(ex["omega_rad_s"]) if is_turn else ex["speed_m_s"]
            vals.append(num / den if den > 0 else np.nan)
        ax1.bar(x + (k - (len(settings) - 1) / 2) * w, vals, w, label=f"{c.name} contact")
    ax1.axhline(1.0, color="k", lw=0.8)
    ax1.set_ylabel("MuJoCo / exact [-]")
    ax1.set_title("Steady speed (yaw rate for rotation): roller-level over rigid model")
    ax1.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax1.grid(True, axis="y", alpha=0.3)
    names = list(cals)
    w = 0.8 / max(1, len(names))
    for k, name in enumerate(names):
        vals = [100 * (cals[name].errors[lb]["max"] or 0.0) for lb in labels]
        ax2.bar(x + (k - (len(names) - 1) / 2) * w, vals, w, label=cals[name].model)
    ax2.axhline(5.0, color="r", lw=0.8, ls="--", label="5 % goal")
    ax2.set_ylabel("error vs MuJoCo [%]")
    ax2.set_title(
        f"Calibrated reduced models ({settings[0].name} contact), fitted: "
        + ", ".join(cals[names[0]].fit_labels),
        fontsize=9,
    )
    ax2.set_yscale("log")
    ax2.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax2.grid(True, axis="y", alpha=0.3)
    fitted = set(cals[names[0]].fit_labels) if names else set()
    ticks = [f"{lb} (fit)" if lb in fitted else lb for lb in labels]
    ax2.set_xticks(x, ticks, rotation=45, ha="right", fontsize=8)
    fig.savefig(stage / "ratios.png", dpi=110)
