"""The paper's printed model against the exact one, erratum by erratum (docs/design.md 3).

Each erratum of docs/design.md section 3 (1-5) and the two points in the docstring of
:mod:`mecanum.dynamics.paper` (6: the missing cos^2 d on the yaw-inertia terms; 7: the
printed "- 4 Mc" in rows 2-3 of eq. 28) gets a short text, a table of numbers that shows
what it changes, and a figure where one helps. :func:`errata_report` returns them as
:class:`ErratumResult` values; :func:`run_errata` writes them (CSV, PNG, ``errata.md`` and
an HTML fragment ``errata.html``) into a directory.

Our choices (marked in the tables too): the paper's Table 1 vehicle and the concrete preset
unless given; the paper's torque 0.1 N m (section 3); roller angles 30-60 deg in 5 deg steps
(the range of the paper's Fig. 7 discussion, 40 and 45 deg, widened); for erratum 5,
slopes of 8-30 deg (a vehicle with F0 = 0.093 rolls only above atan(F0) = 5.3 deg) and
release heights 0.05, 0.10, 0.15 m (the paper's H1-H3 values did not survive).
"""

from __future__ import annotations

import html
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..dynamics import exact, get_model, integrate, model_form, paper
from ..dynamics import kernel as K
from ..dynamics.exact import mass_matrix
from ..dynamics.model import pack
from ..dynamics.paper import PRINTED_PATTERN
from ..io import atomic_write_json, atomic_write_text, staged_output_dir
from ..parallel import progress_callback
from ..plots import save
from ..plots.study import lines, paths
from ..simulate import simulate, simulate_batch, time_to_fraction
from ..surface import Surface, surface_preset
from ..validity import warn_validity
from ..vehicle import G_STANDARD, Vehicle, paper_table_1
from .roller_angle import (
    PAPER_TORQUE_NM,
    PATTERNS,
    initial_acceleration_closed_form,
    longitudinal_mass_kg,
    steady_speed_closed_form,
    time_constant_closed_form,
    time_to_fraction_closed_form,
)

#: The two models the errata set side by side: the exact model and the printed one.
COMPARED = (exact.MODEL.name, paper.MODEL.name)
#: Roller angles of the comparison tables [deg] (our choice, see module docstring).
DEFAULT_ANGLES_DEG = (30.0, 35.0, 40.0, 45.0, 50.0, 55.0, 60.0)
#: Slopes [deg] and release heights [m] of the erratum-5 coast-down trials (our choice).
SLOPES_DEG = (8.0, 10.0, 15.0, 20.0, 30.0)
HEIGHTS_M = (0.05, 0.10, 0.15)


@dataclass(frozen=True)
class ErratumResult:
    """One erratum: number (1-7), title, text (markdown), table, figures (name -> PNG path
    once written, or a matplotlib Figure), numbers (headline values, JSON-able)."""

    number: int
    title: str
    text: str
    table: pd.DataFrame
    figures: dict[str, Any] = field(default_factory=dict)
    numbers: dict[str, Any] = field(default_factory=dict)


# ---- helpers --------------------------------------------------------------------------
def _run(
    vehicle: Vehicle,
    surface: Surface,
    torques: np.ndarray,
    duration_s: float,
    dt_s: float,
    model: str = "exact",
    coriolis: bool = True,
    **options: Any,
) -> dict[str, np.ndarray]:
    """One constant-torque run from rest on the kernel, optionally with the exact model's
    Coriolis coupling removed (erratum 4); returns t, states, wheel rates, resistance and
    the energy balance terms [SI]."""

    form = model_form(model, vehicle, None, **options)
    if not coriolis:
        form = replace(form, c_x=np.zeros(3), c_y=np.zeros(3))
    p = pack(form, vehicle, surface)
    n = int(round(duration_s / dt_s))
    m = np.asarray(torques, dtype=float)
    states, _ = integrate.run_batch(
        np.zeros((1, 6)), 0.0, dt_s, n, 1, np.zeros(1), m[None, None, :], p[None]
    )
    st = np.ascontiguousarray(states[:, 0])
    mm = np.broadcast_to(m, (st.shape[0], 4)).copy()
    rates = np.empty((st.shape[0], 4))
    mres = np.empty((st.shape[0], 4))
    acc = np.empty((st.shape[0], 3))
    stuck = np.empty((st.shape[0], 4), dtype=np.bool_)
    # outputs_block over the whole run is what K.outputs computes; called from here with
    # the argument types of the derived signals' call, it is the specialisation those
    # compile anyway (K.outputs compiled it a second time, for its literal first row)
    K.outputs_block(st, mm, p, 0, st.shape[0], rates, mres, acc, stuck)
    t = np.arange(st.shape[0]) * dt_s
    pm = np.sum(mm * rates, axis=1)
    pr = np.sum(mres * rates, axis=1)

    def cum(y: np.ndarray) -> float:
        return float(np.sum(0.5 * (y[1:] + y[:-1])) * dt_s)

    ke = 0.5 * np.einsum("ni,ij,nj->n", st[:, 3:], mass_matrix(vehicle), st[:, 3:])
    return {
        "t": t,
        "states": st,
        "E_motor": cum(pm),
        "E_res": cum(pr),
        "dKE": float(ke[-1] - ke[0]),
    }


def _angles_vehicles(base: Vehicle, angles_deg: Sequence[float]) -> list[Vehicle]:
    return [base.with_roller_angles(math.radians(a)) for a in angles_deg]


# ---- erratum 1 ------------------------------------------------------------------------
def erratum_1(
    base: Vehicle, surface: Surface, angles_deg: Sequence[float], dt_s: float
) -> ErratumResult:
    """Delta-dependent longitudinal inertia A + D (eq. 28) vs delta-free m + 4 J1/R^2."""

    vehs = _angles_vehicles(base, angles_deg)
    tau_p = [time_constant_closed_form(v, surface, "paper") for v in vehs]
    duration = max(10.0, math.ceil(3.0 * max(tau_p)))  # our choice: 3 time constants
    batch = simulate_batch(
        vehs * 2,
        surface,
        np.full(4, PAPER_TORQUE_NM),
        duration,
        dt_s,
        model=["exact"] * len(vehs) + ["paper"] * len(vehs),
        record_every=max(1, int(round(0.01 / dt_s))),
    )
    t, states = batch.t, batch.states
    rows = []
    for i, (a, v) in enumerate(zip(angles_deg, vehs)):
        c = paper.coefficients(v)
        r = float(v.radii_m[0])
        vstar = steady_speed_closed_form(v, surface, PAPER_TORQUE_NM)
        row = {
            "roller_angle_deg": a,
            "m_eff_exact_kg": longitudinal_mass_kg(v, "exact"),
            "m_eff_printed_kg": longitudinal_mass_kg(v, "paper"),
            "A_plus_2B_plus_D_over_R2_x4_kg": 4.0 * (c["A"] + 2 * c["B"] + c["D"]) / r**2,
            "tau_exact_s": time_constant_closed_form(v, surface, "exact"),
            "tau_printed_s": time_constant_closed_form(v, surface, "paper"),
        }
        row["t23_exact_closed_s"] = time_to_fraction_closed_form(row["tau_exact_s"])
        row["t23_printed_closed_s"] = time_to_fraction_closed_form(row["tau_printed_s"])
        for j, name in ((i, "exact"), (i + len(vehs), "printed")):
            sp = np.hypot(states[:, j, 3], states[:, j, 4])
            row[f"t23_{name}_simulated_s"] = time_to_fraction(t, sp, vstar, 2.0 / 3.0)
        rows.append(row)
    df = pd.DataFrame(rows)

    fig = lines(
        df.roller_angle_deg.to_numpy(),
        {
            "exact, closed form tau ln 3": df.t23_exact_closed_s.to_numpy(),
            "exact, simulated": df.t23_exact_simulated_s.to_numpy(),
            "printed eq. 28, closed form": df.t23_printed_closed_s.to_numpy(),
            "printed eq. 28, simulated": df.t23_printed_simulated_s.to_numpy(),
        },
        "roller angle delta [deg]",
        "time to 2/3 of steady speed [s]",
        "Fig. 7 - acceleration time vs roller angle: printed vs exact model",
        {
            "exact, closed form tau ln 3": "-",
            "exact, simulated": "o",
            "printed eq. 28, closed form": "--",
            "printed eq. 28, simulated": "s",
        },
    )
    at = {a: k for k, a in enumerate(angles_deg)}
    nums: dict[str, Any] = {"t23_exact_s": float(df.t23_exact_closed_s.iloc[0])}
    for a in (40.0, 45.0):
        if a in at:
            nums[f"m_eff_printed_{a:g}deg_kg"] = float(df.m_eff_printed_kg.iloc[at[a]])
            nums[f"t23_printed_{a:g}deg_s"] = float(df.t23_printed_closed_s.iloc[at[a]])
    nums["m_eff_exact_kg"] = float(df.m_eff_exact_kg.iloc[0])
    text = (
        "Eq. (28) divides the longitudinal equation by A + D = m R^2/(8 sin^2 d) + J1, an "
        "effective mass m/(2 sin^2 d) + 4 J1/R^2 that falls as the roller angle grows. Its own "
        "kinetic energy (eq. 22) gives, for equal wheel accelerations, A + 2B + D = m R^2/4 + "
        "J1 (column A_plus_2B_plus_D..., constant), and the exact model gives m + 4 J1/R^2 "
        f"= {nums['m_eff_exact_kg']:.2f} kg at every angle. So the time to 2/3 of the steady "
        f"speed is tau ln 3 = {nums['t23_exact_s']:.2f} s at every angle in the exact model, "
        "while the printed model reproduces the paper's Fig. 7 trend (faster with larger "
        "delta). The two agree only at 45 deg. Steady speed is the same in both (the "
        "resistance balance does not involve the inertia)."
    )
    return ErratumResult(
        1, "Delta-dependent inertia A + D (Fig. 7)", text, df, {"erratum1_fig7.png": fig}, nums
    )


# ---- erratum 2 ------------------------------------------------------------------------
def erratum_2(base: Vehicle, angles_deg: Sequence[float]) -> ErratumResult:
    """Yaw lever: (l cos d + rho sin d) (eq. 7) vs (rho cos d + l sin d) (eqs. 8, 21)."""
    rho, l_ = abs(base.wheels[0].x_m), abs(base.wheels[0].y_m)
    r = float(base.radii_m[0])
    rows = []
    for a in angles_deg:
        d = math.radians(a)
        le = l_ * math.cos(d) + rho * math.sin(d)
        lp = rho * math.cos(d) + l_ * math.sin(d)
        rows.append(
            {
                "roller_angle_deg": a,
                "lever_eq7_m": le,
                "lever_printed_m": lp,
                "yaw_lever_L_exact_m": le / math.cos(d),
                "yaw_lever_L_printed_m": lp / math.cos(d),
                "ratio_printed_to_exact": lp / le,
                # an elongated layout rho = 2 l shows the size of the error (our choice)
                "ratio_printed_to_exact_if_rho_2l": (2 * l_ * math.cos(d) + l_ * math.sin(d))
                / (l_ * math.cos(d) + 2 * l_ * math.sin(d)),
                "wheel_rate_for_1_rad_s_exact_rad_s": le / math.cos(d) / r,
                "wheel_rate_for_1_rad_s_printed_rad_s": lp / math.cos(d) / r,
            }
        )
    df = pd.DataFrame(rows)

    fig = lines(
        df.roller_angle_deg.to_numpy(),
        {
            "exact L = l + rho tan d (eq. 7)": df.yaw_lever_L_exact_m.to_numpy(),
            "printed (rho cos d + l sin d)/cos d (eqs. 8, 21)": df.yaw_lever_L_printed_m.to_numpy(),
        },
        "roller angle delta [deg]",
        "yaw lever L [m]",
        f"Yaw lever vs roller angle (rho = {rho:.2f} m, l = {l_:.2f} m)",
    )
    worst = df.iloc[int(np.argmax(np.abs(np.log(df.ratio_printed_to_exact))))]
    nums = {
        "worst_angle_deg": float(worst.roller_angle_deg),
        "worst_ratio_printed_to_exact": float(worst.ratio_printed_to_exact),
        "worst_ratio_rho_2l": float(worst.ratio_printed_to_exact_if_rho_2l),
    }
    text = (
        "The printed kinematics (eq. 8) and kinetic energy (eq. 21) use the lever "
        "rho cos d + l sin d where eq. (7) gives l cos d + rho sin d. They agree at 45 deg (and "
        "for a square layout rho = l); otherwise the yaw rate a given wheel speed produces, and "
        "the yaw moment a given torque produces, are off by the ratio in the table "
        f"({nums['worst_ratio_printed_to_exact']:.3f} at {nums['worst_angle_deg']:g} deg for "
        "the paper's vehicle, rho and l being our choice, Table 1 gives neither; "
        f"{nums['worst_ratio_rho_2l']:.3f} for an elongated layout rho = 2 l)."
    )
    return ErratumResult(
        2, "Yaw lever rho cos d + l sin d", text, df, {"erratum2_lever.png": fig}, nums
    )


# ---- erratum 3 ------------------------------------------------------------------------
def erratum_3(
    base: Vehicle, surface: Surface, dt_s: float, extra_models: Sequence[str] = ()
) -> ErratumResult:
    """Lateral / yaw torque patterns: the lateral pattern gives no vy in eq. 28.
    ``extra_models`` (e.g. ``("slip",)``) add their lateral run to the figure and numbers."""

    rows = []
    for a in (40.0, 45.0):
        v = base.with_roller_angles(math.radians(a))
        for model in COMPARED:
            for pat in ("lateral", "yaw", "printed"):
                acc = initial_acceleration_closed_form(
                    v, surface, pat, PAPER_TORQUE_NM, model, False
                )
                rows.append(
                    {
                        "roller_angle_deg": a,
                        "model": "exact" if model == exact.MODEL.name else "printed",
                        "pattern": pat,
                        "signs": str(PATTERNS[pat]),
                        "ax_m_s2": acc[0],
                        "ay_m_s2": acc[1],
                        "alpha_rad_s2": acc[2],
                    }
                )
    df = pd.DataFrame(rows)
    v45 = base.with_roller_angles(math.radians(45.0))
    m = np.asarray(PATTERNS["lateral"]) * PAPER_TORQUE_NM
    run_models = [*COMPARED, *extra_models]
    lateral = simulate_batch([v45] * len(run_models), surface, m, 5.0, dt_s, model=run_models)
    t, st = lateral.t, lateral.states
    curves = {"exact: vy": st[:, 0, 4], "printed eq. 28: vy": st[:, 1, 4]}
    styles = {"exact: vy": "-", "printed eq. 28: vy": "--"}
    for k, name in enumerate(extra_models, start=2):
        curves[f"{name}: vy"] = st[:, k, 4]
        styles[f"{name}: vy"] = ":"
    fig = lines(
        t,
        curves,
        "time t [s]",
        "lateral speed $V_y$ [m/s]",
        "Lateral pattern M = 0.1 (-1, 1, 1, -1) N m at 45 deg",
        styles,
    )
    sel = df[(df.roller_angle_deg == 45.0) & (df.pattern == "lateral")]
    nums = {
        "lateral_ay_exact_45_m_s2": float(sel[sel.model == "exact"].ay_m_s2.iloc[0]),
        "lateral_ay_printed_45_m_s2": float(sel[sel.model == "printed"].ay_m_s2.iloc[0]),
        "vy_after_5s_exact_m_s": float(st[-1, 0, 4]),
        "vy_after_5s_printed_m_s": float(st[-1, 1, 4]),
        **{f"vy_after_5s_{name}_m_s": float(st[-1, k, 4]) for k, name in
           enumerate(extra_models, start=2)},
    }  # fmt: skip
    text = (
        "Eq. (28) drives vy and the yaw rate with the same pattern M1 - M2 + M3 - M4. The "
        "kinematics give -M1 + M2 + M3 - M4 for vy and -M1 + M2 - M3 + M4 for yaw. Under the "
        "lateral pattern the printed model does not move at all "
        f"(a_y = {nums['lateral_ay_printed_45_m_s2']:.3g} m/s^2; exact "
        f"{nums['lateral_ay_exact_45_m_s2']:.3g} m/s^2 at 45 deg), and its own pattern "
        "produces lateral and yaw acceleration together, where the exact model turns on the "
        "spot. The printed lateral response scales with cot d / (A + D) (about sin 2d, "
        "largest at 45 deg), the exact one with tan d / (m + 4 J1 tan^2 d / R^2)."
    ) + "".join(
        f" The model {name} (shown for comparison) reaches vy = "
        f"{nums[f'vy_after_5s_{name}_m_s']:.3g} m/s after 5 s (exact: "
        f"{nums['vy_after_5s_exact_m_s']:.3g} m/s)."
        for name in extra_models
    )
    return ErratumResult(
        3, "Lateral and yaw torque patterns", text, df, {"erratum3_lateral.png": fig}, nums
    )


# ---- erratum 4 ------------------------------------------------------------------------
def _run_other(
    vehicle: Vehicle, surface: Surface, torques: np.ndarray, duration_s: float, dt_s: float,
    model: str,
) -> dict[str, Any]:  # fmt: skip
    """A constant-torque run from rest of a model without a linear form (e.g. ``slip``),
    as :func:`_run` returns it; its slip and roller losses count as resistance here."""
    tr = simulate(vehicle, surface, torques, duration_s, dt_s, model=model)
    summ = tr.summary()
    losses = sum(summ.get(f"{k}_energy_J", 0.0) for k in ("slip", "roller"))
    return {
        "t": tr.t,
        "states": np.concatenate([tr.pose, tr.twist], axis=1),
        "E_motor": summ["motor_energy_J"],
        "E_res": summ["resistance_energy_J"] + losses,
        "dKE": summ["kinetic_energy_change_J"],
    }


def erratum_4(
    base: Vehicle, surface: Surface, dt_s: float, extra_models: Sequence[str] = ()
) -> ErratumResult:
    """Independent wheel coordinates: no nonholonomic coupling / Coriolis term.
    ``extra_models`` (e.g. ``("slip",)``) add their run of the same manoeuvre."""

    v = base.with_roller_angles(math.radians(45.0))
    # A turning manoeuvre: forward drive plus a yaw pattern (our choice of magnitudes).
    m = PAPER_TORQUE_NM * np.ones(4) + 0.02 * np.asarray(PATTERNS["yaw"])
    duration = 15.0
    runs = {
        "exact": _run(v, surface, m, duration, dt_s, "exact"),
        "exact without Coriolis": _run(v, surface, m, duration, dt_s, "exact", coriolis=False),
        "printed eq. 28": _run(v, surface, m, duration, dt_s, "paper"),
        **{name: _run_other(v, surface, m, duration, dt_s, name) for name in extra_models},
    }
    rows = []
    for name, r in runs.items():
        s = r["states"]
        bal = r["E_motor"] - r["E_res"] - r["dKE"]
        rows.append(
            {
                "model": name,
                "X_final_m": s[-1, 0],
                "Y_final_m": s[-1, 1],
                "psi_final_rad": s[-1, 2],
                "vx_final_m_s": s[-1, 3],
                "vy_final_m_s": s[-1, 4],
                "omega_final_rad_s": s[-1, 5],
                "max_abs_vy_m_s": float(np.max(np.abs(s[:, 4]))),
                "motor_energy_J": r["E_motor"],
                "resistance_energy_J": r["E_res"],
                "kinetic_energy_change_J": r["dKE"],
                "energy_balance_residual_J": bal,
            }
        )
    df = pd.DataFrame(rows)

    class _T:  # minimal view for the path plot
        def __init__(self, s: np.ndarray) -> None:
            self.X, self.Y = s[:, 0], s[:, 1]

    fig = paths(
        {k: _T(r["states"]) for k, r in runs.items()},
        "Turning manoeuvre M = 0.1 (1,1,1,1) + 0.02 (-1,1,-1,1) N m, 15 s, 45 deg",
    )
    ex, pr = runs["exact"]["states"][-1], runs["printed eq. 28"]["states"][-1]
    nums = {
        "final_position_gap_m": float(math.hypot(ex[0] - pr[0], ex[1] - pr[1])),
        "max_abs_vy_exact_m_s": float(df.max_abs_vy_m_s.iloc[0]),
        "energy_residual_exact_J": float(df.energy_balance_residual_J.iloc[0]),
        "energy_residual_printed_J": float(df.energy_balance_residual_J.iloc[2]),
    }
    text = (
        "Eq. (27) treats the four wheel angles as independent generalised coordinates. The "
        "vehicle has three degrees of freedom (the compatibility condition, eq. 9) and the "
        "projection onto them brings a body-frame Coriolis term m omega (vy, -vx): in a turn "
        "the body slips sideways (vy != 0) in the exact model, never in the printed one. The "
        "table runs a turning manoeuvre in the exact model, in the exact model with the "
        "Coriolis term removed (erratum 4 alone) and in the printed model (all errata): the "
        f"final positions differ by {nums['final_position_gap_m']:.2f} m (the printed "
        "model's own vy comes from the shared torque pattern of erratum 3, not from a "
        "Coriolis term). The exact model "
        "closes its energy balance (motor = resistance + kinetic energy, residual "
        f"{nums['energy_residual_exact_J']:.2g} J, RK4 and trapezoid error); the printed model "
        f"does not ({nums['energy_residual_printed_J']:.3g} J, kinetic energy counted with the "
        "true inertia)."
    )
    return ErratumResult(
        4,
        "Independent wheel coordinates, no Coriolis coupling",
        text,
        df,
        {"erratum4_turn.png": fig},
        nums,
    )


# ---- erratum 5 ------------------------------------------------------------------------
def coastdown_trial(
    vehicle: Vehicle, surface: Surface, slope_rad: float, height_m: float
) -> dict[str, float]:
    """A slope-then-flat coast-down from rest (paper section 2.3, Fig. 4), in closed form.

    On the slope m_eff v' = m g (sin a - (K v + F0) cos a); on the flat m_eff v' =
    -m g (K v + F0) (normal load G cos a on the slope, G on the flat; m_eff = m + 4 J1/R^2).
    Returns S_d = H / sin a, S_n (flat distance to rest), the total time and the mean speed
    of eq. (35) [m, m, s, m/s].
    """
    from scipy.optimize import brentq

    m, me, g = vehicle.mass_kg, vehicle.longitudinal_effective_mass_kg, G_STANDARD
    k, f0 = surface.rolling_K_s_per_m, surface.rolling_F0
    sd = height_m / math.sin(slope_rad)
    ts = me / (m * g * k * math.cos(slope_rad))
    vinf = (math.tan(slope_rad) - f0) / k
    if vinf <= 0:
        raise ValueError("slope too shallow for the vehicle to roll")
    td = brentq(lambda t: vinf * (t - ts * (1 - math.exp(-t / ts))) - sd, 1e-12, 1e6)
    v0 = vinf * (1 - math.exp(-td / ts))
    tf = me / (m * g * k)
    c = f0 / k
    tstop = tf * math.log((v0 + c) / c)
    sn = tf * v0 - c * tstop
    total = td + tstop
    return {"S_d_m": sd, "S_n_m": sn, "time_s": total, "v_mean_m_s": (sd + sn) / total}


def fit_eq36(
    heights_m: Sequence[float],
    s_d: Sequence[float],
    s_n: Sequence[float],
    v_mean: Sequence[float],
    weight: float,
) -> tuple[float, float]:
    """Least-squares (F0, K) from eq. (36): H = (F0 + K v) (w S_d + S_n) with w = sin a as
    printed or cos a as the normal load requires (erratum 5) [-, s/m]."""
    s_d, s_n, v = (np.asarray(x, float) for x in (s_d, s_n, v_mean))
    u = weight * s_d + s_n
    a = np.stack([u, v * u], axis=1)
    f0, k = np.linalg.lstsq(a, np.asarray(heights_m, float), rcond=None)[0]
    return float(f0), float(k)


def erratum_5(
    vehicle: Vehicle,
    surface: Surface,
    slopes_deg: Sequence[float] = SLOPES_DEG,
    heights_m: Sequence[float] = HEIGHTS_M,
) -> ErratumResult:
    """Coast-down slope term: sin(alpha) (eq. 36) vs cos(alpha)."""

    k0, f00 = surface.rolling_K_s_per_m, surface.rolling_F0
    rows = []
    for a_deg in slopes_deg:
        a = math.radians(a_deg)
        trials = [coastdown_trial(vehicle, surface, a, h) for h in heights_m]
        sd = [t["S_d_m"] for t in trials]
        sn = [t["S_n_m"] for t in trials]
        vm = [t["v_mean_m_s"] for t in trials]
        # (i) data that obey eq. 36 with cos exactly: isolates the sin/cos erratum
        h_cons = [(f00 + k0 * v) * (math.cos(a) * d + n) for v, d, n in zip(vm, sd, sn)]
        f_c, k_c = fit_eq36(h_cons, sd, sn, vm, math.cos(a))
        f_s, k_s = fit_eq36(h_cons, sd, sn, vm, math.sin(a))
        # (ii) the simulated trials themselves (mean-speed approximation of eq. 36 included)
        f_tc, k_tc = fit_eq36(heights_m, sd, sn, vm, math.cos(a))
        f_ts, k_ts = fit_eq36(heights_m, sd, sn, vm, math.sin(a))
        ratio = [(math.cos(a) * d + n) / (math.sin(a) * d + n) for d, n in zip(sd, sn)]
        rows.append(
            {
                "slope_deg": a_deg,
                "F0_true": f00,
                "K_true_s_per_m": k0,
                "F0_sin_consistent": f_s,
                "K_sin_consistent_s_per_m": k_s,
                "F0_bias_sin_pct": 100 * (f_s / f00 - 1),
                "K_bias_sin_pct": 100 * (k_s / k0 - 1),
                "f_ratio_sin_to_cos_mean": float(np.mean(ratio)),
                "F0_cos_trials": f_tc,
                "K_cos_trials_s_per_m": k_tc,
                "F0_sin_trials": f_ts,
                "K_sin_trials_s_per_m": k_ts,
                "check_F0_cos_consistent": f_c,
                "check_K_cos_consistent_s_per_m": k_c,
            }
        )
    df = pd.DataFrame(rows)
    fig = lines(
        df.slope_deg.to_numpy(),
        {
            "F0 bias with sin (eq. 36 as printed) [%]": df.F0_bias_sin_pct.to_numpy(),
            "K bias with sin (eq. 36 as printed) [%]": df.K_bias_sin_pct.to_numpy(),
        },
        "slope alpha [deg]",
        "bias of the identified coefficient [%]",
        "Eq. 36 with sin(alpha) instead of cos(alpha): bias of F0 and K",
        {
            "F0 bias with sin (eq. 36 as printed) [%]": "o-",
            "K bias with sin (eq. 36 as printed) [%]": "s--",
        },
    )
    i10 = int(np.argmin(np.abs(df.slope_deg - 10.0)))
    nums = {
        "slope_deg": float(df.slope_deg.iloc[i10]),
        "F0_bias_sin_pct": float(df.F0_bias_sin_pct.iloc[i10]),
        "K_bias_sin_pct": float(df.K_bias_sin_pct.iloc[i10]),
    }
    hs = ", ".join(f"{h:g}" for h in heights_m)
    text = (
        "Eq. (36) balances the height lost against the rolling work with sin(alpha) on the "
        "slope distance; the normal load on the slope is G cos(alpha), so the work is "
        "(F0 + K v) G (cos(alpha) S_d + S_n). With sin the slope distance is under-weighted "
        "and the coefficients come out too large: on data that obey the corrected balance, "
        f"at {nums['slope_deg']:g} deg F0 is {nums['F0_bias_sin_pct']:+.0f} % and K "
        f"{nums['K_bias_sin_pct']:+.0f} % off (release heights {hs} m, "
        "our choice). The bias shrinks with the slope and vanishes at 45 deg. The *_trials "
        "columns fit closed-form coast-down trials (slope then flat, true F0, K of the "
        "surface): there the corrected reading still carries the mean-speed approximation of "
        "eqs. 35-36 in K (not an erratum of the printing; the identification module fits the "
        "trajectory instead), and the sin reading adds the bias above."
    )
    return ErratumResult(
        5,
        "Coast-down slope term sin vs cos (eq. 36)",
        text,
        df,
        {"erratum5_slope_bias.png": fig},
        nums,
    )


# ---- paper.py point 1 (erratum 6): cos^2 on the yaw inertia -------------------------------
def erratum_6(base: Vehicle, angles_deg: Sequence[float]) -> ErratumResult:
    """Missing cos^2 d on the I_C terms of A, C, D: the printed yaw inertia is too large."""

    rows = []
    for a in angles_deg:
        v = base.with_roller_angles(math.radians(a))
        d = math.radians(a)
        c = paper.coefficients(v)
        r = float(v.radii_m[0])
        j1 = float(v.spin_inertias_kgm2[0])
        jc = v.yaw_inertia_kgm2
        m = np.asarray(PATTERNS["yaw"]) * PAPER_TORQUE_NM
        pat = np.array(PRINTED_PATTERN)
        ex = initial_acceleration_closed_form(
            v, surface_preset("concrete"), "yaw", PAPER_TORQUE_NM, "exact", False
        )[2]
        pr = initial_acceleration_closed_form(
            v, surface_preset("concrete"), "yaw", PAPER_TORQUE_NM, "paper", False
        )[2]
        yaw_restored = jc * math.cos(d) ** 2 * r**2 / (4 * c["Lp"] ** 2) + j1
        pr_fixed = -r * math.cos(d) / (4 * c["Lp"] * yaw_restored) * (pat @ m)
        rows.append(
            {
                "roller_angle_deg": a,
                "yaw_accel_exact_rad_s2": ex,
                "yaw_accel_printed_rad_s2": pr,
                "yaw_accel_printed_cos2_restored_rad_s2": pr_fixed,
                "printed_over_exact": pr / ex,
                "restored_over_exact": pr_fixed / ex,
                "printed_yaw_term_A2CD_kgm2": c["A"] + 2 * c["C"] - c["D"],
                "restored_yaw_term_kgm2": yaw_restored,
            }
        )
    df = pd.DataFrame(rows)
    fig = lines(
        df.roller_angle_deg.to_numpy(),
        {
            "exact": df.yaw_accel_exact_rad_s2.to_numpy(),
            "printed eq. 28": df.yaw_accel_printed_rad_s2.to_numpy(),
            "printed, cos^2 d restored": df.yaw_accel_printed_cos2_restored_rad_s2.to_numpy(),
        },
        "roller angle delta [deg]",
        r"initial yaw acceleration [rad/s$^2$]",
        "Yaw acceleration under M = 0.1 (-1, 1, -1, 1) N m (drive only)",
        {"exact": "-", "printed eq. 28": "--", "printed, cos^2 d restored": ":"},
    )
    i45 = [i for i, a in enumerate(angles_deg) if abs(a - 45.0) < 1e-9]
    nums = {}
    if i45:
        nums["printed_over_exact_45"] = float(df.printed_over_exact.iloc[i45[0]])
        nums["restored_over_exact_45"] = float(df.restored_over_exact.iloc[i45[0]])
    text = (
        "Eq. (21) puts cos^2 d on psi_dot^2 in the kinetic energy, but the I_C terms of "
        "A, C and D (eqs. 23-26) lack it, so the printed yaw inertia A + 2C - D = "
        "I_C R^2/(4 Lp^2) + J1 is 1/cos^2 d too large (2x at 45 deg). Under the yaw pattern "
        "the printed model turns at "
        + (f"{nums['printed_over_exact_45']:.2f}" if i45 else "a fraction")
        + " of the exact yaw acceleration at 45 deg; with cos^2 d restored it agrees with the "
        "exact model at 45 deg "
        + (f"(ratio {nums['restored_over_exact_45']:.4f})" if i45 else "")
        + " and keeps the lever error of erratum 2 elsewhere. (The printed model also routes "
        "this pattern through its lateral row, erratum 3.)"
    )
    return ErratumResult(
        6,
        "Missing cos^2 d on the yaw-inertia terms (paper.py note)",
        text,
        df,
        {"erratum6_yaw_inertia.png": fig},
        nums,
    )


# ---- paper.py point 2 (erratum 7): "-4 Mc" in rows 2-3 of eq. 28 -------------------------
def erratum_7(
    base: Vehicle,
    surface: Surface,
    dt_s: float,
    duration_s: float = 25.0,
    extra_models: Sequence[str] = (),
) -> ErratumResult:
    """Rows 2-3 of eq. 28 printed with "- 4 Mc": resistance="pattern" vs "literal".
    ``extra_models`` (e.g. ``("slip",)``) add their run under the same torques."""

    rows, series = [], {}
    t = None
    for a in (40.0, 45.0):
        v = base.with_roller_angles(math.radians(a))
        m = np.full(4, PAPER_TORQUE_NM)
        for name, model, opts in (
            ("exact", "exact", {}),
            ("printed, pattern reading", "paper", {"resistance": "pattern"}),
            ("printed, literal -4Mc", "paper", {"resistance": "literal"}),
            *((name, name, {}) for name in extra_models),
        ):
            tr = simulate(
                v, surface, m, duration_s, dt_s, model=model, record_every=10,
                check_validity=False, **opts,
            )  # fmt: skip
            # simulate()'s validity warnings from the derived signals (the same numbers,
            # bitwise, as its adhesion-extent pass, a kernel of its own that a quick report
            # then need not compile: about 13 CPU-s; 2,501 samples per run here)
            warn_validity(tr.validity(adhesion=False, from_signals=True))
            t = tr.t
            rows.append(
                {
                    "roller_angle_deg": a,
                    "model": name,
                    "vx_final_m_s": tr.vx[-1],
                    "vy_final_m_s": tr.vy[-1],
                    "omega_final_rad_s": tr.omega[-1],
                    "X_final_m": tr.X[-1],
                    "Y_final_m": tr.Y[-1],
                    "psi_final_rad": tr.psi[-1],
                }
            )
            if a == 45.0:
                series[f"{name}: vy"] = tr.vy
    df = pd.DataFrame(rows)
    fig = lines(
        t,
        series,
        "time t [s]",
        "lateral speed $V_y$ [m/s]",
        "Fig. 5 - V_y under M_i = 0.1 N m: eq. 28 read with pattern vs literal -4Mc (45 deg)",
        {k: s for k, s in zip(series, ("-", "--", ":", "-."))},
    )
    lit = df[(df.model == "printed, literal -4Mc") & (df.roller_angle_deg == 45.0)].iloc[0]
    nums = {
        "literal_vy_final_45_m_s": float(lit.vy_final_m_s),
        "literal_omega_final_45_rad_s": float(lit.omega_final_rad_s),
        "literal_Y_final_45_m": float(lit.Y_final_m),
    }
    text = (
        "Rows 2-3 of eq. (28) print '- 4 Mc' where eq. (27) gives each wheel its own "
        "M_s - Mc. Read literally (4 Mc = the sum of the wheels' resistance moments), equal "
        "torques drive a lateral drift and a yaw: after 25 s at 45 deg vy = "
        f"{nums['literal_vy_final_45_m_s']:.3g} m/s and omega = "
        f"{nums['literal_omega_final_45_rad_s']:.3g} rad/s, which the paper's own Fig. 5 "
        "(vy = 0) does not show. The pattern reading (resistance through the same pattern as "
        "the torques, the default) keeps vy = 0 and matches the exact model at 45 deg."
    )
    return ErratumResult(
        7,
        "Printed '-4 Mc' in rows 2-3 of eq. 28 (paper.py note)",
        text,
        df,
        {"erratum7_literal.png": fig},
        nums,
    )


# ---- the report -----------------------------------------------------------------------
def check_errata_inputs(vehicle: Vehicle, surface: Surface, dt_s: float) -> None:
    """Raise :class:`UserInputError` for inputs the comparisons cannot use: a step outside
    0 < dt_s <= 0.05 s, a floor without speed-dependent resistance (K = 0: the time constant
    m / (4 K P) of erratum 1 and the coast-down of erratum 5 are infinite), or a floor the
    paper's run or the coast-down slopes cannot move the vehicle on (F0 too high)."""
    from ..errors import UserInputError, require_positive

    dt = require_positive("--dt", dt_s)
    if dt > 0.05:
        raise UserInputError("--dt", dt_s, "0 < dt <= 0.05 s (RK4 accuracy; our bound)")
    name = f"surface {surface.name!r}"
    if not surface.rolling_K_s_per_m > 0:
        raise UserInputError(
            f"{name}: rolling_K_s_per_m",
            surface.rolling_K_s_per_m,
            "K > 0 for the errata (the time constant m / (4 K P) is infinite at K = 0)",
        )
    p, r = float(vehicle.loads_N[0]), float(vehicle.radii_m[0])
    f0_max = min(PAPER_TORQUE_NM / (p * r), math.tan(math.radians(min(SLOPES_DEG))))
    if not surface.rolling_F0 < f0_max:
        raise UserInputError(
            f"{name}: rolling_F0",
            surface.rolling_F0,
            f"F0 < {f0_max:.4g} for the errata (above it the paper's {PAPER_TORQUE_NM} N m run "
            f"or the {min(SLOPES_DEG):g} deg coast-down slope cannot move the vehicle)",
        )


def errata_report(
    vehicle: Vehicle | None = None,
    surface: Surface | None = None,
    angles_deg: Sequence[float] = DEFAULT_ANGLES_DEG,
    dt_s: float = 1e-3,
    progress: Any = None,
    extra_models: Sequence[str] = (),
) -> list[ErratumResult]:
    """All seven comparisons (module docstring), figures as matplotlib Figures.

    ``vehicle`` defaults to the paper's Table 1 vehicle, ``surface`` to the concrete preset
    (illustrative, calibrated on section 3's statements). ``extra_models``: registered
    models shown beside exact and printed where a simulated run makes sense (errata 3, 4
    and 7, the runs; e.g. ``("slip",)``); the closed-form errata (1, 2, 5, 6) compare the
    printed equations with the exact ones and have no third model.
    """
    base = vehicle if vehicle is not None else paper_table_1()
    surf = surface if surface is not None else surface_preset("concrete")
    check_errata_inputs(base, surf, dt_s)
    extra = tuple(m for m in dict.fromkeys(extra_models) if m not in COMPARED)
    for m in extra:
        get_model(m, "--model")
    report = progress_callback(progress)
    jobs = [
        lambda: erratum_1(base, surf, angles_deg, dt_s),
        lambda: erratum_2(base, angles_deg),
        lambda: erratum_3(base, surf, dt_s, extra),
        lambda: erratum_4(base, surf, dt_s, extra),
        lambda: erratum_5(base, surf),
        lambda: erratum_6(base, angles_deg),
        lambda: erratum_7(base, surf, dt_s, extra_models=extra),
    ]
    out = []
    for i, job in enumerate(jobs):
        report("errata", i, len(jobs))
        out.append(job())
    report("errata", len(jobs), len(jobs))
    return out


def _md_table(df: pd.DataFrame, digits: int = 4) -> str:
    def fmt(x: Any) -> str:
        if isinstance(x, (float, np.floating)):
            return "-" if not np.isfinite(x) else f"{x:.{digits}g}"
        return str(x)

    head = "| " + " | ".join(df.columns) + " |"
    sep = "| " + " | ".join("---" for _ in df.columns) + " |"
    body = ["| " + " | ".join(fmt(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join([head, sep, *body])


def errata_markdown(results: Sequence[ErratumResult], figure_prefix: str = "") -> str:
    """A markdown section: one subsection per erratum (text, table, figure links)."""
    parts = ["## The paper's printed model against the exact model", ""]
    for r in results:
        parts += [f"### Erratum {r.number}: {r.title}", "", r.text, "", _md_table(r.table), ""]
        for name in r.figures:
            parts += [f"![{r.title}]({figure_prefix}{Path(name).name})", ""]
    return "\n".join(parts)


def errata_html(results: Sequence[ErratumResult], figure_prefix: str = "") -> str:
    """The same section as an HTML fragment (no <html>/<body>)."""
    parts = ["<section class='errata'><h2>The paper's printed model against the exact model</h2>"]
    for r in results:
        parts.append(f"<h3>Erratum {r.number}: {html.escape(r.title)}</h3>")
        parts.append(f"<p>{html.escape(r.text)}</p>")
        parts.append(r.table.to_html(index=False, float_format=lambda x: f"{x:.4g}", border=0))
        for name in r.figures:
            src = html.escape(f"{figure_prefix}{Path(name).name}")
            parts.append(f"<figure><img src='{src}' alt='{html.escape(r.title)}'></figure>")
    parts.append("</section>")
    return "\n".join(parts)


@dataclass(frozen=True)
class ErrataOutput:
    """What :func:`run_errata` wrote: out_dir, files (name -> path), the results (figures
    replaced by their PNG paths), key numbers per erratum and the wall time [s]."""

    out_dir: Path
    files: dict[str, Path]
    results: list[ErratumResult]
    key_numbers: dict[str, Any]
    elapsed_s: float


def run_errata(
    out_dir: str | Path,
    vehicle: Vehicle | None = None,
    surface: Surface | None = None,
    angles_deg: Sequence[float] = DEFAULT_ANGLES_DEG,
    dt_s: float = 1e-3,
    progress: Any = None,
    extra_models: Sequence[str] = (),
) -> ErrataOutput:
    """Write every erratum's table (``erratumN.csv``), figures (PNG), ``errata.md``,
    ``errata.html`` and ``errata.json`` (key numbers) into ``out_dir`` (staged)."""

    t0 = time.perf_counter()
    results = errata_report(vehicle, surface, angles_deg, dt_s, progress, extra_models)
    out = Path(out_dir)
    files: dict[str, Path] = {}
    written = []
    with staged_output_dir(out) as stage:
        for r in results:
            name = f"erratum{r.number}.csv"
            atomic_write_text(stage / name, r.table.to_csv(index=False, float_format="%.10g"))
            files[name] = out / name
            figs = {}
            for fname, fig in r.figures.items():
                save(fig, stage / fname)
                files[fname] = out / fname
                figs[fname] = out / fname
            written.append(replace(r, figures=figs))
        atomic_write_text(stage / "errata.md", errata_markdown(written))
        atomic_write_text(stage / "errata.html", errata_html(written))
        files["errata.md"] = out / "errata.md"
        files["errata.html"] = out / "errata.html"
        key = {f"erratum_{r.number}": {"title": r.title, **r.numbers} for r in written}
        atomic_write_json(stage / "errata.json", key)
        files["errata.json"] = out / "errata.json"
    return ErrataOutput(out, files, written, key, time.perf_counter() - t0)
