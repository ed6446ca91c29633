"""The roller-angle study (paper section 3, Figs. 5-7), traction, lateral/yaw authority and
efficiency, for the exact and the printed model, and on request the model ``slip``.

The paper's case (section 3): M1 = M2 = M3 = M4 = 0.1 N m from rest for 25 s; it reports a
steady speed of 1.17 m/s reached at t = 20 s and a time to 2/3 of it (0.78 m/s) that falls
as the roller angle grows (Fig. 7). With the exact model, straight motion under equal
torques does not depend on the roller angle (docs/design.md 3):

    v* = (M / (P R) - F0) / K,    tau = (m + 4 J1 / R^2) / (4 K P),    t_2/3 = tau ln 3

while the printed eq. (28) divides by A + D, i.e. an effective mass m / (2 sin^2 d) + 4 J1/R^2
(erratum 1): tau_paper = (m / (2 sin^2 d) + 4 J1 / R^2) / (4 K P), the whole source of Fig. 7.

Every angle, surface and model runs as one batch of the compiled kernel
(:func:`mecanum.simulate.simulate_batch`), or as chunks of it on Dask
(:func:`mecanum.parallel.run_tasks`); the numbers do not depend on which.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..dynamics import kernel as K
from ..dynamics import paper, straight
from ..dynamics.layout import KERNEL_PARAMS
from ..dynamics.paper import PRINTED_PATTERN
from ..dynamics.registry import get_model, model_names
from ..errors import UserInputError, require_positive
from ..io import atomic_write_json, atomic_write_text, staged_output_dir
from ..kinematics import PATTERNS as KIN_PATTERNS
from ..parallel import MAX_KERNEL_BATCH, ProgressFn, check_workers, progress_callback, run_tasks
from ..simulate import simulate_batch, time_to_fraction, validate_run
from ..surface import SURFACE_PRESETS, Surface, load_surface_library, surface_preset
from ..vehicle import MAX_ROLLER_ANGLE_RAD, Vehicle, paper_table_1
from .efficiency import (
    DEFAULT_SPEED_M_S,
    efficiency_cases,
    kernel_params,
    slip_efficiency_cases,
    slip_steady_state,
    steady_twist,
    with_ratio_to_forward,
)

#: The paper's drive in section 3: 0.1 N m on every wheel.
PAPER_TORQUE_NM = 0.1
#: The paper's run length for Figs. 5-6 (section 3: steady at t = 20 s; our 25 s shows it).
PAPER_DURATION_S = 25.0
#: Values the paper reports in section 3 (1.17 m/s steady, 0.78 m/s = 2/3 of it).
PAPER_STEADY_SPEED_M_S = 1.17
PAPER_TWO_THIRDS_SPEED_M_S = 0.78

#: Torque patterns (signs of M_1..M_4) for the lateral / yaw authority table.
#: "lateral" and "yaw" follow from the kinematics (docs/design.md 3, erratum 3); "printed" is
#: the pattern eq. (28) uses for both vy and yaw.
PATTERNS: dict[str, tuple[float, float, float, float]] = {
    **{k: KIN_PATTERNS[k] for k in ("forward", "lateral", "yaw")},
    "printed": PRINTED_PATTERN,
}

#: The models the study runs by default: every registered model with a linear form (the
#: no-slip family, the paper's subject: exact and printed).
MODELS = tuple(n for n in model_names() if get_model(n).form is not None)
#: Every model the study can run (``models=``): the default ones and ``slip``, whose wheels
#: slide on the floor. For ``slip`` the steady speed comes from a Newton solve of its
#: right-hand side, the lateral/yaw authority table is not made (from rest its contact
#: forces start at zero and build up with the creep: no instantaneous authority), and the
#: efficiency rows come from :func:`.efficiency.slip_efficiency_cases` (forward and
#: lateral; same torques and same speed as the exact model).
ALL_MODELS = model_names()


def _has_form(model: str) -> bool:
    return get_model(model).form is not None


# ---- checks of user input -----------------------------------------------------------------------
#: Smallest roller angle of a study [deg]. Our choice: the printed model's straight-run
#: mass m / (2 sin^2 d) is 1.3e4 m at 0.5 deg; below, its linear algebra overflows.
MIN_STUDY_ANGLE_DEG = 0.5


def check_roller_angle_deg(field_: str, a: float, spec: str) -> float:
    """``a`` [deg] as float if MIN_STUDY_ANGLE_DEG <= a <= 89 deg (the printed model divides
    by sin d, the exact one by cos d), else UserInputError naming ``field_`` and what the
    user typed (``spec``)."""
    lim = math.degrees(MAX_ROLLER_ANGLE_RAD)
    if not (math.isfinite(a) and MIN_STUDY_ANGLE_DEG <= a <= lim + 1e-9):
        raise UserInputError(
            field_,
            spec,
            f"roller angles in degrees with {MIN_STUDY_ANGLE_DEG:g} <= angle <= {lim:g}",
        )
    return float(a)


def resolve_surfaces(
    names: Sequence[str] | str, library: str | Path | dict[str, Surface] | None = None
) -> list[Surface]:
    """Surfaces by name (``all``: every preset and library entry), library first."""
    lib = load_surface_library(library) if isinstance(library, (str, Path)) else library
    if isinstance(names, str):
        names = [names]
    names = [n.strip() for n in names for n in str(n).split(",") if n.strip()]
    if not names:
        raise UserInputError("--surface", "", "a surface name or all")
    if "all" in names:
        seen = list(SURFACE_PRESETS) + [n for n in (lib or {}) if n not in SURFACE_PRESETS]
        names = seen
    out, seen_names = [], set()
    for n in names:
        if n in seen_names:
            continue
        seen_names.add(n)
        out.append(surface_preset(n, lib))
    return out


# ---- closed forms ---------------------------------------------------------------------
#: The straight-line closed forms live in :mod:`mecanum.dynamics.straight`.
steady_speed_closed_form = straight.steady_speed_m_s
longitudinal_mass_kg = straight.effective_mass_kg
time_constant_closed_form = straight.time_constant_s
time_to_fraction_closed_form = straight.time_to_fraction_s


def initial_acceleration_closed_form(
    vehicle: Vehicle, surface: Surface, pattern: str, torque_Nm: float, model: str, resist: bool
) -> np.ndarray:
    """Body acceleration (ax, ay, alpha) from rest under a pattern of |M_i| = torque
    [m/s^2, m/s^2, rad/s^2], equal roller angle d, symmetric layout.

    Exact model (docs/design.md 3; J^T J diagonal for equal d): generalised forces
    (4/R)(M_f, t M_l, L M_y) against inertias m + 4 J1/R^2, m + 4 J1 t^2/R^2,
    I_C + 4 J1 L^2/R^2 (t = tan d, L = l + rho t). Printed model (eq. 28): vx from the sum
    of torques over A + D, vy and yaw both from (1, -1, 1, -1).M. With ``resist`` every
    wheel starts against its full breakaway F0 P R (the stiction law of the kernel).
    """

    m = np.asarray(PATTERNS[pattern]) * torque_Nm
    p, r = float(vehicle.loads_N[0]), float(vehicle.radii_m[0])
    net = m - (np.sign(m) * surface.rolling_F0 * p * r if resist else 0.0)
    return _INITIAL_ACCEL[model](vehicle, net)


def _initial_accel_exact(vehicle: Vehicle, net: np.ndarray) -> np.ndarray:
    """Closed form of the exact model (see :func:`initial_acceleration_closed_form`)."""
    r = float(vehicle.radii_m[0])
    d = float(vehicle.roller_angles_rad[0])
    j1 = float(vehicle.spin_inertias_kgm2[0])
    t = math.tan(d)
    rho, l_ = abs(vehicle.wheels[0].x_m), abs(vehicle.wheels[0].y_m)
    big_l = l_ + rho * t
    s = np.array(KIN_PATTERNS["lateral"])
    yaw = np.array(KIN_PATTERNS["yaw"])
    fx = np.sum(net) / r
    fy = t * (s @ net) / r
    mz = big_l * (yaw @ net) / r
    return np.array(
        [
            fx / (vehicle.mass_kg + 4 * j1 / r**2),
            fy / (vehicle.mass_kg + 4 * j1 * t**2 / r**2),
            mz / (vehicle.yaw_inertia_kgm2 + 4 * j1 * big_l**2 / r**2),
        ]
    )


def _initial_accel_printed(vehicle: Vehicle, net: np.ndarray) -> np.ndarray:
    """Closed form of the printed eq. (28) (see :func:`initial_acceleration_closed_form`)."""

    r = float(vehicle.radii_m[0])
    d = float(vehicle.roller_angles_rad[0])
    c = paper.coefficients(vehicle)
    pat = np.array(PRINTED_PATTERN)
    a_d = c["A"] + c["D"]
    return np.array(
        [
            r / (4 * a_d) * np.sum(net),
            -r * (math.cos(d) / math.sin(d)) / (4 * a_d) * (pat @ net),
            -r * math.cos(d) / (4 * c["Lp"] * (c["A"] + 2 * c["C"] - c["D"])) * (pat @ net),
        ]
    )


#: The closed form of each model for :func:`initial_acceleration_closed_form`.
_INITIAL_ACCEL = {"exact": _initial_accel_exact, "paper": _initial_accel_printed}


# ---- cases and the batch worker --------------------------------------------------------
@dataclass(frozen=True)
class StudyCase:
    """One simulated vehicle of the study (SI units).

    Attributes: label (e.g. "45" or "40,45,45,40"), roller angles (4) [rad], surface,
    model, wheel torques (4) [N m], group ("paper-case" or "efficiency:<direction>").
    """

    label: str
    angles_rad: tuple[float, float, float, float]
    surface: Surface
    model: str
    torques_Nm: tuple[float, float, float, float]
    group: str = "paper-case"
    target_speed_m_s: float | None = None


def _vehicle(base: Vehicle, case: StudyCase) -> Vehicle:
    return base.with_roller_angles(np.asarray(case.angles_rad))


def simulate_cases(
    cases: Sequence[StudyCase], base: Vehicle, duration_s: float, dt_s: float, record_every: int
) -> list[dict[str, Any]]:
    """Simulate ``cases`` in one call of the batch kernel and reduce each run to a record
    (plain numbers and short arrays, cheap to send between processes). Pure."""

    vehicles = [_vehicle(base, c) for c in cases]
    batch = simulate_batch(
        vehicles,
        [c.surface for c in cases],
        np.array([c.torques_Nm for c in cases]),
        duration_s,
        dt_s,
        model=[c.model for c in cases],
        record_every=record_every,
    )
    out = []
    for c, veh, tr in zip(cases, vehicles, batch.trajectories):
        equal = veh.has_equal_roller_angles
        if _has_form(c.model):
            sol = steady_twist(veh, c.surface, c.torques_Nm, tr.twist[-1], c.model, dt_s)
        else:  # slip: Newton on its own right-hand side from the end of the run
            full = slip_steady_state(veh, c.surface, c.torques_Nm, tr.states[-1], dt_s)
            sol = None if full is None else full[3:6]
        v_star = float(math.hypot(sol[0], sol[1])) if sol is not None else math.nan
        speed = tr.speed
        target = c.target_speed_m_s if c.target_speed_m_s is not None else v_star
        t23 = time_to_fraction(tr.t, speed, target, 2.0 / 3.0) if target > 0 else None
        t95 = time_to_fraction(tr.t, speed, target, 0.95) if target > 0 else None
        e_m = float(tr.cumulative(tr.motor_power)[-1])
        e_r = float(tr.cumulative(tr.resistance_power)[-1])
        dist = float(tr.cumulative(speed)[-1])
        lim = (
            np.array([c.surface.adhesion_longitudinal, c.surface.adhesion_lateral])
            * veh.loads_N[:, None]
        )
        rec: dict[str, Any] = {
            "label": c.label,
            "group": c.group,
            "surface": c.surface.name,
            "model": c.model,
            "angles_deg": [float(a) for a in np.degrees(c.angles_rad)],
            "equal_angles": equal,
            "torques_Nm": list(c.torques_Nm),
            "target_speed_m_s": c.target_speed_m_s,
            "v_star_m_s": v_star,
            "steady_twist": None if sol is None else [float(x) for x in sol],
            "v_final_m_s": float(speed[-1]),
            "t_two_thirds_s": math.nan if t23 is None else t23,
            "t_95_s": math.nan if t95 is None else t95,
            "vy_max_abs_m_s": float(np.max(np.abs(tr.vy))),
            "omega_max_abs_rad_s": float(np.max(np.abs(tr.omega))),
            "final_pose": [float(x) for x in tr.pose[-1]],
            "distance_m": dist,
            "motor_energy_J": e_m,
            "resistance_energy_J": e_r,
            "kinetic_energy_J": float(tr.kinetic_energy[-1]),
            "force_start_N": tr.contact_force[0].tolist(),
            "force_end_N": tr.contact_force[-1].tolist(),
            "adhesion_use_start": tr.adhesion_use[0].tolist(),
            "adhesion_use_end": tr.adhesion_use[-1].tolist(),
            "adhesion_limit_N": lim.tolist(),
            "max_adhesion_use": float(np.max(tr.adhesion_use)),
            "no_slip_model": bool(get_model(c.model).no_slip),
            "adhesion_exceeded_from_s": tr.validity()["adhesion_exceeded_from_s"],
            "accel_start": tr.accel[0].tolist(),
            "t": tr.t,
            "twist": tr.twist,
        }
        if equal:
            tau = time_constant_closed_form(veh, c.surface, c.model)
            rec["tau_closed_s"] = tau
            rec["t_two_thirds_closed_s"] = time_to_fraction_closed_form(tau)
            rec["v_star_closed_m_s"] = (
                steady_speed_closed_form(veh, c.surface, c.torques_Nm[0])
                if c.group == "paper-case"
                else math.nan
            )
        out.append(rec)
    return out


# ---- the study ------------------------------------------------------------------------
@dataclass(frozen=True)
class StudyResult:
    """What :func:`run_roller_angle_study` wrote and found.

    Attributes: out_dir; files (name -> path, every file written); tables (name ->
    DataFrame: "summary", "traction", "lateral_yaw", "efficiency"); key_numbers (JSON-able
    headline numbers, also in study.json); timings_s (stage -> wall time [s]).
    """

    out_dir: Path
    files: dict[str, Path]
    tables: dict[str, pd.DataFrame]
    key_numbers: dict[str, Any]
    timings_s: dict[str, float] = field(default_factory=dict)


def _label(angles_deg: Sequence[float]) -> str:
    a = list(angles_deg)
    if max(a) - min(a) < 1e-12:
        return f"{a[0]:g}"
    return ",".join(f"{x:g}" for x in a)


def build_cases(
    angle_sets_deg: Sequence[Sequence[float]],
    surfaces: Sequence[Surface],
    models: Sequence[str],
    torque_Nm: float = PAPER_TORQUE_NM,
) -> list[StudyCase]:
    """The paper's case for every angle set x surface x model (the printed model only for
    equal angles, which is all eq. 28 describes)."""
    cases = []
    for angles in angle_sets_deg:
        a = tuple(float(math.radians(x)) for x in angles)
        for s in surfaces:
            for m in models:
                if not get_model(m).supports(paper_table_1().with_roller_angles(np.array(a))):
                    continue
                cases.append(
                    StudyCase(_label(angles), a, s, m, (torque_Nm,) * 4, "paper-case")  # type: ignore[arg-type]
                )
    return cases


def _chunks(items: list, n: int) -> list[list]:
    return [items[i : i + n] for i in range(0, len(items), n)]


def _run_cases(
    cases: list[StudyCase],
    base: Vehicle,
    duration_s: float,
    dt_s: float,
    record_every: int,
    workers: int | None,
    scheduler: str | None,
    report: ProgressFn,
    stage: str,
) -> list[dict[str, Any]]:
    if workers is None and not scheduler:
        report(stage, 0, 1)
        recs = simulate_cases(cases, base, duration_s, dt_s, record_every)
        report(stage, 1, 1)
        return recs
    groups = _chunks(cases, MAX_KERNEL_BATCH)
    done = [0]

    def on_result(i: int, _res: Any) -> None:
        done[0] += 1
        report(stage, done[0], len(groups))

    report(stage, 0, len(groups))
    res = run_tasks(
        simulate_cases,
        [(g, base, duration_s, dt_s, record_every) for g in groups],
        workers,
        scheduler,
        on_result,
    )
    return [r for part in res for r in part]


def _summary_table(recs: list[dict[str, Any]]) -> pd.DataFrame:
    rows = []
    for r in recs:
        row = {
            "case": r["label"],
            "surface": r["surface"],
            "model": r["model"],
            **{f"delta_{i + 1}_deg": a for i, a in enumerate(r["angles_deg"])},
            "torque_Nm": r["torques_Nm"][0],
            "v_star_closed_m_s": r.get("v_star_closed_m_s", math.nan),
            "v_star_m_s": r["v_star_m_s"],
            "v_final_m_s": r["v_final_m_s"],
            "tau_closed_s": r.get("tau_closed_s", math.nan),
            "t_two_thirds_closed_s": r.get("t_two_thirds_closed_s", math.nan),
            "t_two_thirds_s": r["t_two_thirds_s"],
            "vy_max_abs_m_s": r["vy_max_abs_m_s"],
            "omega_max_abs_rad_s": r["omega_max_abs_rad_s"],
            "X_final_m": r["final_pose"][0],
            "Y_final_m": r["final_pose"][1],
            "psi_final_rad": r["final_pose"][2],
            "distance_m": r["distance_m"],
            "motor_energy_J": r["motor_energy_J"],
            "resistance_energy_J": r["resistance_energy_J"],
            "resistance_share": (
                r["resistance_energy_J"] / r["motor_energy_J"]
                if r["motor_energy_J"] > 0
                else math.nan
            ),
            "energy_per_metre_J_m": (
                r["motor_energy_J"] / r["distance_m"] if r["distance_m"] > 0 else math.nan
            ),
            "max_adhesion_use": r["max_adhesion_use"],
            # a no-slip run that demands more than the adhesion (slip bounds the force)
            "slip_predicted": bool(r["no_slip_model"] and r["max_adhesion_use"] > 1.0),
            "adhesion_exceeded_from_s": r["adhesion_exceeded_from_s"],
        }
        rows.append(row)
    return pd.DataFrame(rows)


def _traction_table(recs: list[dict[str, Any]]) -> pd.DataFrame:
    rows = []
    for r in recs:
        for i in range(4):
            rows.append(
                {
                    "case": r["label"],
                    "surface": r["surface"],
                    "model": r["model"],
                    "wheel": i + 1,
                    "F_long_start_N": r["force_start_N"][i][0],
                    "F_lat_start_N": r["force_start_N"][i][1],
                    "F_long_steady_N": r["force_end_N"][i][0],
                    "F_lat_steady_N": r["force_end_N"][i][1],
                    "limit_long_N": r["adhesion_limit_N"][i][0],
                    "limit_lat_N": r["adhesion_limit_N"][i][1],
                    "adhesion_use_start": r["adhesion_use_start"][i],
                    "adhesion_use_steady": r["adhesion_use_end"][i],
                }
            )
    return pd.DataFrame(rows)


def lateral_yaw_table(
    base: Vehicle,
    angle_sets_deg: Sequence[Sequence[float]],
    surfaces: Sequence[Surface],
    models: Sequence[str],
    torque_Nm: float = PAPER_TORQUE_NM,
    dt_s: float = 1e-3,
) -> pd.DataFrame:
    """Initial body acceleration from rest under each torque pattern of :data:`PATTERNS`
    with |M_i| = ``torque_Nm``: the drive alone (B M) and with the starting resistance
    (the kernel's right-hand side at rest) [m/s^2, rad/s^2], with the closed forms of
    :func:`initial_acceleration_closed_form` for equal angles."""

    rows = []
    for angles in angle_sets_deg:
        veh = base.with_roller_angles(np.radians(np.asarray(angles, float)))
        equal = veh.has_equal_roller_angles
        for s in surfaces:
            for model in models:
                if not get_model(model).supports(veh) or not _has_form(model):
                    continue  # slip has no instantaneous authority from rest (ALL_MODELS)
                p = kernel_params(veh, s, model, dt_s)
                b = KERNEL_PARAMS.get(p, "B")
                for name, pat in PATTERNS.items():
                    m = np.asarray(pat) * torque_Nm
                    ds = np.empty(6)
                    K.deriv(np.zeros(6), m, p, ds)
                    drive = b @ m
                    row = {
                        "case": _label(angles),
                        "surface": s.name,
                        "model": model,
                        "pattern": name,
                        "M_1_Nm": m[0],
                        "M_2_Nm": m[1],
                        "M_3_Nm": m[2],
                        "M_4_Nm": m[3],
                        "ax_drive_m_s2": drive[0],
                        "ay_drive_m_s2": drive[1],
                        "alpha_drive_rad_s2": drive[2],
                        "ax_start_m_s2": ds[3],
                        "ay_start_m_s2": ds[4],
                        "alpha_start_rad_s2": ds[5],
                        "held_at_rest": bool(K.is_stuck(np.zeros(6), m, p)),
                    }
                    if equal:
                        cf = initial_acceleration_closed_form(veh, s, name, torque_Nm, model, False)
                        row.update(
                            ax_closed_m_s2=cf[0], ay_closed_m_s2=cf[1], alpha_closed_rad_s2=cf[2]
                        )
                    rows.append(row)
    return pd.DataFrame(rows)


def _efficiency_runs(
    eff: pd.DataFrame, base: Vehicle, surfaces: Sequence[Surface]
) -> list[StudyCase]:
    by_name = {s.name: s for s in surfaces}
    cases = []
    for row in eff.itertuples(index=False):
        angles = tuple(math.radians(getattr(row, f"delta_{i + 1}_deg")) for i in range(4))
        torques = tuple(float(getattr(row, f"M_{i + 1}_Nm")) for i in range(4))
        cases.append(
            StudyCase(
                row.case,
                angles,  # type: ignore[arg-type]
                by_name[row.surface],
                row.model,
                torques,  # type: ignore[arg-type]
                f"efficiency:{row.direction}",
                float(row.speed_m_s),
            )
        )
    return cases


def _key_numbers(summary: pd.DataFrame, eff: pd.DataFrame) -> dict[str, Any]:
    key: dict[str, Any] = {
        "paper_reported": {
            "steady_speed_m_s": PAPER_STEADY_SPEED_M_S,
            "two_thirds_speed_m_s": PAPER_TWO_THIRDS_SPEED_M_S,
            "source": "paper section 3",
        }
    }
    t23: dict[str, dict[str, dict[str, float]]] = {}
    for row in summary.itertuples(index=False):
        t23.setdefault(row.surface, {}).setdefault(row.model, {})[row.case] = row.t_two_thirds_s
    key["time_to_two_thirds_s"] = t23
    vs: dict[str, dict[str, float]] = {}
    for row in summary.itertuples(index=False):
        vs.setdefault(row.surface, {})[f"{row.model}:{row.case}"] = row.v_star_m_s
    key["steady_speed_m_s"] = vs
    if not eff.empty:
        e: dict[str, Any] = {}
        for row in eff.itertuples(index=False):
            e.setdefault(row.surface, {}).setdefault(row.model, {}).setdefault(row.direction, {})[
                row.case
            ] = row.energy_per_metre_J_m
        key["energy_per_metre_J_m"] = e
    return key


def run_roller_angle_study(
    angles_deg: Sequence[float] | Sequence[Sequence[float]],
    surfaces: Sequence[Surface | str] | str = ("concrete",),
    out_dir: str | Path = "roller_angle_study",
    models: Sequence[str] = MODELS,
    duration_s: float = PAPER_DURATION_S,
    dt_s: float = 1e-3,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Any = None,
    *,
    vehicle: Vehicle | None = None,
    surface_library: str | Path | dict[str, Surface] | None = None,
    torque_Nm: float = PAPER_TORQUE_NM,
    efficiency_speed_m_s: float | None = None,
    record_every: int | None = None,
    figures: bool = True,
) -> StudyResult:
    """Run the roller-angle study and write its tables, figures and ``study.json``.

    Args:
        angles_deg: roller angles [deg], one per run (all wheels), or per-wheel sets of four
            (wheels 1..4; exact model only).
        surfaces: Surface objects or names (``"all"``: every preset / library entry).
        out_dir: output directory (staged: written only when complete).
        models: names of registered models (:data:`ALL_MODELS`; default :data:`MODELS`,
            the no-slip ones; ``slip`` as described at :data:`ALL_MODELS`).
        duration_s, dt_s: run length and RK4 step [s] (paper section 3: 0.1 N m, 25 s).
        workers, scheduler: run on Dask (see :func:`mecanum.parallel.run_tasks`).
        progress: None, a callable (stage, done, total) or a rich Progress.
        vehicle: base vehicle (default: the paper's Table 1 vehicle).
        torque_Nm: equal wheel torque of the paper's case [N m] (paper: 0.1).
        efficiency_speed_m_s: common cruising speed of the efficiency table [m/s]
            (default 0.5, our choice; see :mod:`.efficiency`).
        record_every: keep every k-th step (default: every 10 ms).
        figures: write the PNG figures.

    Writes ``roller_angle_summary.csv``, ``traction.csv``, ``lateral_yaw.csv``,
    ``efficiency.csv``, ``speed_vs_time.csv``, the figures ``fig5_vx_vy.png``,
    ``fig6_speed_40_45.png``, ``fig7_time_to_two_thirds.png``, ``lateral_yaw.png``,
    ``efficiency.png``, ``efficiency_heatmap.png``, ``traction.png`` and ``study.json``.
    """
    from .. import __version__

    timings: dict[str, float] = {}
    t_all = time.perf_counter()
    report = progress_callback(progress)
    for m in models:
        if m not in ALL_MODELS:
            raise UserInputError("--model", m, f"one of {', '.join(ALL_MODELS)}")
    if not models:
        raise UserInputError("--model", "none", f"one or more of {', '.join(ALL_MODELS)}")
    base = vehicle if vehicle is not None else paper_table_1()
    sets: list[tuple[float, ...]] = []
    for a in angles_deg:
        if isinstance(a, (int, float, np.floating)):
            sets.append((float(a),) * 4)
        else:
            v = tuple(float(x) for x in a)
            if len(v) != 4:
                raise UserInputError("--angle-set", list(v), "four angles (wheels 1..4)")
            sets.append(v)
    if not sets:
        raise UserInputError("--angles", "none", "at least one roller angle")
    for s in sets:
        for a in s:
            check_roller_angle_deg("--angles", a, ",".join(f"{x:g}" for x in s))
    if isinstance(surfaces, str) or any(isinstance(s, str) for s in surfaces):
        names = [surfaces] if isinstance(surfaces, str) else surfaces
        surfs = resolve_surfaces([s for s in names if isinstance(s, str)], surface_library) + [
            s for s in names if isinstance(s, Surface)
        ]
    else:
        surfs = list(surfaces)  # type: ignore[arg-type]
    n_steps = validate_run(duration_s, dt_s, 1)
    if record_every is None:
        record_every = max(1, int(round(0.01 / dt_s)))
        while n_steps % record_every:
            record_every -= 1
    validate_run(duration_s, dt_s, record_every)
    speed = DEFAULT_SPEED_M_S if efficiency_speed_m_s is None else efficiency_speed_m_s
    require_positive("efficiency_speed_m_s", speed)
    check_workers(workers)

    # 1. the paper's case: every angle x surface x model in one batch
    t0 = time.perf_counter()
    cases = build_cases(sets, surfs, models, torque_Nm)
    recs = _run_cases(
        cases, base, duration_s, dt_s, record_every, workers, scheduler, report, "paper case"
    )
    timings["paper_case_s"] = time.perf_counter() - t0
    summary = _summary_table(recs)
    traction = _traction_table(recs)

    # 2. lateral and yaw authority of the same torque budget
    t0 = time.perf_counter()
    lat = lateral_yaw_table(base, sets, surfs, models, torque_Nm, dt_s)
    timings["lateral_yaw_s"] = time.perf_counter() - t0

    # 3. efficiency: steady torques at a common speed, checked by runs from rest
    t0 = time.perf_counter()
    vehicles = [(_label(s), base.with_roller_angles(np.radians(s))) for s in sets]
    eff = efficiency_cases(vehicles, surfs, [m for m in models if _has_form(m)], speed, dt_s=dt_s)
    if "slip" in models:
        slip_eff = slip_efficiency_cases(vehicles, surfs, speed, dt_s=dt_s)
        eff = with_ratio_to_forward(pd.concat([eff, slip_eff], ignore_index=True))
    eff_recs = _run_cases(
        _efficiency_runs(eff, base, surfs),
        base,
        duration_s,
        dt_s,
        record_every,
        workers,
        scheduler,
        report,
        "efficiency",
    )
    # the steady speed the torques M* hold (solved from the end of the run) and whether a
    # start from rest gets there within the run (our tolerance: 2 %)
    eff["held_speed_m_s"] = [r["v_star_m_s"] for r in eff_recs]
    eff["run_v_final_m_s"] = [r["v_final_m_s"] for r in eff_recs]
    eff["run_reaches_speed"] = [abs(r["v_final_m_s"] - speed) <= 0.02 * speed for r in eff_recs]
    eff["run_time_to_95pct_s"] = [r["t_95_s"] for r in eff_recs]
    eff["run_motor_energy_J"] = [r["motor_energy_J"] for r in eff_recs]
    eff["run_resistance_energy_J"] = [r["resistance_energy_J"] for r in eff_recs]
    eff["run_resistance_share"] = [
        r["resistance_energy_J"] / r["motor_energy_J"] if r["motor_energy_J"] > 0 else math.nan
        for r in eff_recs
    ]
    eff["run_max_adhesion_use"] = [r["max_adhesion_use"] for r in eff_recs]
    timings["efficiency_s"] = time.perf_counter() - t0

    key = _key_numbers(summary, eff)
    files: dict[str, Path] = {}
    t0 = time.perf_counter()
    out = Path(out_dir)
    with staged_output_dir(out) as stage:

        def csv(name: str, df: pd.DataFrame) -> None:
            atomic_write_text(stage / name, df.to_csv(index=False, float_format="%.10g"))
            files[name] = out / name

        csv("roller_angle_summary.csv", summary)
        csv("traction.csv", traction)
        csv("lateral_yaw.csv", lat)
        csv("efficiency.csv", eff)
        ts = {"t_s": recs[0]["t"]} if recs else {}
        for r in recs:
            tag = f"[{r['model']}|{r['surface']}|{r['label']}]"
            ts[f"vx_m_s{tag}"] = r["twist"][:, 0]
            ts[f"vy_m_s{tag}"] = r["twist"][:, 1]
            ts[f"speed_m_s{tag}"] = np.hypot(r["twist"][:, 0], r["twist"][:, 1])
        ts_df = pd.DataFrame(ts).iloc[:: max(1, int(round(0.1 / (dt_s * record_every))))]
        csv("speed_vs_time.csv", ts_df)
        if figures:
            from ..plots import save
            from ..plots import study as P

            figs = {
                "fig5_vx_vy.png": P.fig5_vx_vy(recs, surfs[0].name),
                "fig6_speed_40_45.png": P.fig6_speed(recs, surfs[0].name),
                "fig7_time_to_two_thirds.png": P.fig7_time_to_two_thirds(summary),
                "lateral_yaw.png": P.lateral_yaw(lat, surfs[0].name),
                "efficiency.png": P.efficiency(eff),
                "efficiency_heatmap.png": P.efficiency_heatmap(eff, "exact"),
                "traction.png": P.traction(summary, traction),
            }
            for name, fig in figs.items():
                if fig is None:
                    continue
                save(fig, stage / name)
                files[name] = out / name
        timings["write_s"] = time.perf_counter() - t0
        timings["total_s"] = time.perf_counter() - t_all
        files["study.json"] = out / "study.json"
        atomic_write_json(
            stage / "study.json",
            {
                "study": "roller-angle",
                "paper": "Tong et al. (2024), section 3, Figs. 5-7",
                "software": {"mecanum": __version__},
                "config": {
                    "angle_sets_deg": [list(s) for s in sets],
                    "surfaces": [s.describe() for s in surfs],
                    "surface_provenance": {s.name: s.provenance for s in surfs},
                    "models": list(models),
                    "duration_s": duration_s,
                    "dt_s": dt_s,
                    "record_every": record_every,
                    "torque_Nm": torque_Nm,
                    "efficiency_speed_m_s": speed,
                    "vehicle": base.describe(),
                    "workers": workers,
                    "scheduler": scheduler,
                },
                "key_numbers": key,
                "files": sorted(files),
                "timings_s": timings,
            },
        )
    return StudyResult(
        out,
        files,
        {"summary": summary, "traction": traction, "lateral_yaw": lat, "efficiency": eff},
        key,
        timings,
    )
