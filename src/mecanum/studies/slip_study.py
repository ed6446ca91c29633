"""Where wheel slip matters: the model ``slip`` against ``exact`` (traction-limited
acceleration, onset of adhesion use > 1, lateral efficiency with roller losses).

**Traction-limited acceleration.** Equal torques M per wheel from rest on a floor with
longitudinal adhesion theta_x. The exact (no-slip) model accelerates as

    m_eff vx' = 4 (M - (K vx + F0) P R) / R,   so  vx(T) = v* (1 - exp(-T / tau))

(v* and tau of :mod:`mecanum.dynamics.straight`): its mean acceleration over a window T,
vx(T) / T, grows linearly with M whatever the floor. Its contacts demand the force m a / 4
along x, i.e. F = m a / (4 cos delta) along the roller axis; the adhesion ellipse allows
F_max = N / sqrt((cos d / theta_x)^2 + (sin d / theta_y)^2) there, so the no-slip run is
valid only while a <= a_slide = 4 cos(d) F_max / m: from rest, up to the torque

    M_onset = F0 P R + R m_eff cos(d) F_max / m                                 (onset)

(docs/slip.md, "Grip limit"). Above it the exact model's run reports adhesion use > 1
(``adhesion_exceeded_from_s``, the AdhesionExceededWarning), and ``slip``'s wheels spin:
its acceleration saturates near a_slide (lossless rollers: exactly; with roller losses a
little above, since the spinning wheel drags its rollers across their axes), never above
theta_x g: the floor force of each wheel stays inside its ellipse, whose extent along x is
theta_x N, so m a <= theta_x sum N = theta_x m g.

**Lateral efficiency.** :func:`.efficiency.slip_efficiency_cases`: the energy per metre of
``slip`` (default roller losses) at the exact model's cruising speed, and the speed it
holds under the exact model's torques.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import numpy as np
import pandas as pd

from ..dynamics import straight
from ..surface import Surface
from ..validity import PhysicsValidityWarning
from ..vehicle import Vehicle

#: Window over which the mean forward acceleration vx(T) / T is taken [s]. Our choice:
#: long against the wheels' spin-up (milliseconds on marble), short against the time
#: constant (about 5 s), so that the K v term stays small.
ACCEL_WINDOW_S = 0.5
#: Torques per wheel of the acceleration sweep [N m]. Our choice: from the paper's 0.1 N m
#: to 1.2 N m, beyond the onset torque of every preset floor (0.15 N m on marble to about
#: 0.3 N m on concrete at 45 deg), denser around the onsets.
SWEEP_TORQUES_NM = (0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.6, 0.8, 1.0, 1.2)


def sliding_limit_m_s2(vehicle: Vehicle, surface: Surface) -> float:
    """a_slide = 4 cos(d) F_max / m [m/s^2]: the largest forward acceleration the no-slip
    contact (force along the roller axis) can carry; equal wheels (module docstring)."""
    d = float(vehicle.roller_angles_rad[0])
    n = float(vehicle.loads_N[0])
    f_max = n / math.hypot(
        math.cos(d) / surface.adhesion_longitudinal, math.sin(d) / surface.adhesion_lateral
    )
    return 4.0 * math.cos(d) * f_max / vehicle.mass_kg


def adhesion_bound_m_s2(vehicle: Vehicle, surface: Surface) -> float:
    """theta_x sum(N) / m [m/s^2] (theta_x g for the preset vehicle, whose loads are its
    weight): no floor force inside the adhesion ellipses can accelerate the body more."""
    return surface.adhesion_longitudinal * float(np.sum(vehicle.loads_N)) / vehicle.mass_kg


def onset_torque_Nm(vehicle: Vehicle, surface: Surface) -> float:
    """M_onset [N m]: the equal torque from rest at which the exact model's contact force
    reaches the adhesion limit (module docstring)."""
    p, r = float(vehicle.loads_N[0]), float(vehicle.radii_m[0])
    m_eff = straight.effective_mass_kg(vehicle, "exact")
    return surface.rolling_F0 * p * r + r * m_eff * sliding_limit_m_s2(vehicle, surface) / 4.0


def exact_mean_acceleration_m_s2(
    vehicle: Vehicle, surface: Surface, torque_Nm: float, window_s: float = ACCEL_WINDOW_S
) -> float:
    """vx(T) / T of the exact model from rest under equal torques, in closed form
    v* (1 - exp(-T / tau)) / T [m/s^2] (0 below the breakaway torque)."""
    v_star = straight.steady_speed_m_s(vehicle, surface, torque_Nm)
    tau = straight.time_constant_s(vehicle, surface, "exact")
    return v_star * (1.0 - math.exp(-window_s / tau)) / window_s


def traction_limited_acceleration(
    vehicle: Vehicle,
    surfaces: Sequence[Surface],
    torques_Nm: Sequence[float] = SWEEP_TORQUES_NM,
    window_s: float = ACCEL_WINDOW_S,
    dt_s: float = 1e-3,
    models: Sequence[str] = ("exact", "slip"),
) -> pd.DataFrame:
    """Mean forward acceleration vx(T) / T [m/s^2] from rest under equal torques, per floor,
    torque and model (one batch per floor, fewer than 32 vehicles: the serial kernels).

    Columns: surface, model, torque_Nm, accel_m_s2 (simulated), accel_exact_closed_m_s2,
    sliding_limit_m_s2 (a_slide), adhesion_bound_m_s2 (theta_x g), onset_torque_Nm,
    max_adhesion_use, adhesion_exceeded_from_s (the validity field of a no-slip run;
    None/NaN if never), wheel_rim_over_body_speed (mean R phi_dot over vx at T: 1 when
    rolling, > 1 when spinning), slip_energy_J (contact slip dissipation, ``slip`` only).
    """
    from ..simulate import simulate_batch

    n = int(round(window_s / dt_s))
    rows = []
    for surf in surfaces:
        cases = [(m, float(tq)) for tq in torques_Nm for m in models]
        with warnings.catch_warnings():  # the validity fields are read below instead
            warnings.simplefilter("ignore", PhysicsValidityWarning)
            batch = simulate_batch(
                [vehicle] * len(cases),
                surf,
                np.array([[tq] * 4 for _, tq in cases]),
                n * dt_s,
                dt_s,
                model=[m for m, _ in cases],
                record_every=n,
            )
        a_slide = sliding_limit_m_s2(vehicle, surf)
        bound = adhesion_bound_m_s2(vehicle, surf)
        onset = onset_torque_Nm(vehicle, surf)
        for (model, tq), tr in zip(cases, batch.trajectories):
            vx = float(tr.vx[-1])
            rim = float(np.mean(tr.wheel_rates[-1] * vehicle.radii_m))
            val = tr.validity()
            summ = tr.summary()
            rows.append(
                {
                    "surface": surf.name,
                    "model": model,
                    "torque_Nm": tq,
                    "accel_m_s2": vx / (n * dt_s),
                    "accel_exact_closed_m_s2": exact_mean_acceleration_m_s2(
                        vehicle, surf, tq, n * dt_s
                    ),
                    "sliding_limit_m_s2": a_slide,
                    "adhesion_bound_m_s2": bound,
                    "onset_torque_Nm": onset,
                    "max_adhesion_use": float(np.max(tr.adhesion_use)),
                    "adhesion_exceeded_from_s": (
                        math.nan
                        if val["adhesion_exceeded_from_s"] is None
                        else val["adhesion_exceeded_from_s"]
                    ),
                    "wheel_rim_over_body_speed": rim / vx if vx > 0 else math.nan,
                    "slip_energy_J": float(summ.get("slip_energy_J", math.nan)),
                }
            )
    df = pd.DataFrame(rows)
    df.attrs["window_s"] = n * dt_s
    return df


def onset_table(acc: pd.DataFrame) -> pd.DataFrame:
    """Per floor: theta_x g, a_slide and the onset torque in closed form, the first torque
    of the sweep at which the exact run reports adhesion use > 1, and at the largest
    torque the accelerations of both models and the slip model's wheel spin [SI]."""
    rows = []
    for surf, g in acc.groupby("surface", sort=False):
        ex = g[g.model == "exact"].sort_values("torque_Nm")
        sl = g[g.model == "slip"].sort_values("torque_Nm")
        flagged = ex[np.isfinite(ex.adhesion_exceeded_from_s.astype(float))]
        top = float(g.torque_Nm.max())
        row = {
            "floor": surf,
            "theta_x g [m/s^2]": float(g.adhesion_bound_m_s2.iloc[0]),
            "a_slide [m/s^2]": float(g.sliding_limit_m_s2.iloc[0]),
            "onset torque, closed form [N m]": float(g.onset_torque_Nm.iloc[0]),
            "first flagged torque (exact) [N m]": (
                float(flagged.torque_Nm.iloc[0]) if len(flagged) else math.nan
            ),
            f"exact at {top:g} N m [m/s^2]": (
                float(ex.accel_m_s2.iloc[-1]) if len(ex) else math.nan
            ),
            f"slip at {top:g} N m [m/s^2]": float(sl.accel_m_s2.iloc[-1]) if len(sl) else math.nan,
            "slip wheel rim / body speed [-]": (
                float(sl.wheel_rim_over_body_speed.iloc[-1]) if len(sl) else math.nan
            ),
        }
        rows.append(row)
    return pd.DataFrame(rows)


def lateral_efficiency_table(eff: pd.DataFrame) -> pd.DataFrame:
    """Per floor and roller angle (equal angles): the lateral energy per metre of ``exact``
    and ``slip`` at the common speed [J/m], their ratio to forward travel [-], and the
    speed ``slip`` holds under the exact model's torques as a fraction of it [-]."""
    df = eff[(eff.direction == "lateral") & eff.case.map(lambda c: "," not in str(c))]
    rows = []
    for (surf, case), g in df.groupby(["surface", "case"], sort=False):
        ex, sl = g[g.model == "exact"], g[g.model == "slip"]
        if ex.empty or sl.empty:
            continue
        rows.append(
            {
                "floor": surf,
                "roller angle [deg]": float(case),
                "exact [J/m]": float(ex.energy_per_metre_J_m.iloc[0]),
                "slip [J/m]": float(sl.energy_per_metre_J_m.iloc[0]),
                "exact lateral/forward [-]": float(ex.ratio_to_forward.iloc[0]),
                "slip lateral/forward [-]": float(sl.ratio_to_forward.iloc[0]),
                "slip speed, same torques [-]": float(sl.speed_ratio_to_exact.iloc[0]),
            }
        )
    return pd.DataFrame(rows)
