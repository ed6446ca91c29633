"""Motor sizing for a duty cycle: a path driven with a speed profile, a payload, a floor.

The duty cycle is turned into a desired body twist (:func:`twist_along_path`), the torques
it needs come from :func:`mecanum.inverse.inverse_dynamics` (exact model), and
:func:`size_motor` condenses them into what a drive-train choice needs per wheel: peak and
RMS torque, peak speed and power, energy per metre, and whether the motor (torque-speed
envelope, current limit) and the grip (adhesion use <= 1) suffice, with the times where not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np
from scipy.integrate import trapezoid

from .control.trajectories import ReferencePath
from .errors import UserInputError, require_nonnegative, require_positive
from .inverse import InverseDynamics, inverse_dynamics
from .motor import Motor
from .surface import Surface
from .vehicle import G_STANDARD, Vehicle

HEADINGS = ("fixed", "tangent")


def trapezoidal_profile(
    length_m: float, speed_m_s: float, accel_m_s2: float, dt_s: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rest-to-rest speed profile over ``length_m``: accelerate at ``accel_m_s2`` to
    ``speed_m_s``, cruise, brake at the same rate (a triangle when the path is too short to
    reach the speed: v_peak = sqrt(L a)). Returns t, arc length s, speed v, accel a (SI),
    sampled every ``dt_s`` with the last sample at the end of the path."""
    length = require_positive("duty.length_m", length_m)
    vmax = require_positive("duty.speed_m_s", speed_m_s)
    amax = require_positive("duty.accel_m_s2", accel_m_s2)
    dt = require_positive("duty.dt_s", dt_s)
    vp = min(vmax, math.sqrt(length * amax))
    t1 = vp / amax
    t2 = t1 + (length - vp * vp / amax) / vp
    total = t2 + t1
    n = max(2, int(math.ceil(total / dt)) + 1)
    t = np.linspace(0.0, total, n)
    a = np.where(t < t1, amax, np.where(t < t2, 0.0, -amax))
    v = np.where(t < t1, amax * t, np.where(t < t2, vp, np.maximum(0.0, amax * (total - t))))
    s = np.where(
        t < t1,
        0.5 * amax * t * t,
        np.where(t < t2, 0.5 * vp * t1 + vp * (t - t1), length - 0.5 * amax * (total - t) ** 2),
    )
    return t, np.minimum(s, length), v, a


def twist_along_path(
    path: ReferencePath,
    t: np.ndarray,
    s: np.ndarray,
    speed: np.ndarray,
    accel: np.ndarray,
    heading: Literal["fixed", "tangent"] = "fixed",
) -> tuple[np.ndarray, np.ndarray]:
    """Body twist (n, 3) and its rate (n, 3) for travel along ``path`` with arc length s(t),
    speed v(t) and tangential acceleration a(t).

    With unit tangent T, normal N = (-T_y, T_x) and curvature kappa at s, the world velocity
    is v T and the world acceleration a T + kappa v^2 N. ``heading="fixed"`` keeps the body
    at the path's start heading (an omnidirectional crab): nu = R^T v T, nu_dot = R^T (a T +
    kappa v^2 N), omega = 0. ``heading="tangent"`` turns the body with the path: nu = (v, 0,
    kappa v), nu_dot = (a, 0, kappa a + kappa' v^2) (the centripetal force then comes from
    the body-frame Coriolis term of the model).
    """
    if heading not in HEADINGS:
        raise UserInputError("duty.heading", heading, f"one of {list(HEADINGS)}")
    tab = path.table
    arc = tab[:, 5]
    tx = np.interp(s, arc, tab[:, 2])
    ty = np.interp(s, arc, tab[:, 3])
    norm = np.hypot(tx, ty)
    tx, ty = tx / norm, ty / norm
    kappa = np.interp(s, arc, tab[:, 4])
    zero = np.zeros_like(t)
    if heading == "tangent":
        dk = np.interp(s, arc, np.gradient(tab[:, 4], arc))
        twist = np.stack([speed, zero, kappa * speed], axis=1)
        rate = np.stack([accel, zero, kappa * accel + dk * speed * speed], axis=1)
        return twist, rate
    psi0 = math.atan2(tab[0, 3], tab[0, 2])
    c, sn = math.cos(psi0), math.sin(psi0)
    wx, wy = speed * tx, speed * ty
    ax = accel * tx - kappa * speed * speed * ty
    ay = accel * ty + kappa * speed * speed * tx
    twist = np.stack([c * wx + sn * wy, -sn * wx + c * wy, zero], axis=1)
    rate = np.stack([c * ax + sn * ay, -sn * ax + c * ay, zero], axis=1)
    return twist, rate


def with_payload(vehicle: Vehicle, payload_kg: float) -> Vehicle:
    """The vehicle carrying a payload [kg] spread evenly over the rectangle of its wheel
    centres (our choice: its yaw inertia is that of a uniform plate 2 rho x 2 l, m (4 rho^2 +
    4 l^2) / 12), the load shared equally by the four wheels."""
    mp = require_nonnegative("duty.payload_kg", payload_kg)
    if mp == 0.0:
        return vehicle
    pos = vehicle.positions_m
    a, b = np.ptp(pos[:, 0]), np.ptp(pos[:, 1])
    loaded = vehicle.with_loads(vehicle.loads_N + mp * G_STANDARD / 4.0)
    return replace(
        loaded,
        mass_kg=vehicle.mass_kg + mp,
        yaw_inertia_kgm2=vehicle.yaw_inertia_kgm2 + mp * (a * a + b * b) / 12.0,
        name=f"{vehicle.name} + {mp:g} kg payload",
    )


@dataclass(frozen=True)
class SizingResult:
    """Per-wheel figures of a duty cycle (arrays of 4, SI units) and the verdict.

    ``motor_ok`` / ``grip_ok``: every duty point inside the motor's torque-speed and current
    limits / inside the adhesion limit; ``motor_short_s`` / ``grip_short_s``: the time
    intervals (start, end) [s] where not.
    """

    inverse: InverseDynamics
    distance_m: float
    peak_torque_Nm: np.ndarray
    rms_torque_Nm: np.ndarray
    peak_speed_rad_s: np.ndarray
    peak_power_W: np.ndarray
    energy_per_m_J: float
    max_adhesion_use: np.ndarray
    grip_ok: bool
    grip_short_s: list[tuple[float, float]]
    motor_ok: bool | None
    motor_short_s: list[tuple[float, float]]
    rms_current_A: np.ndarray | None
    peak_current_A: np.ndarray | None

    def summary(self) -> dict[str, Any]:
        """JSON-ready figures with unit suffixes."""

        def wheels(a):
            return None if a is None else [float(x) for x in a]

        return {
            "distance_m": self.distance_m,
            "duration_s": float(self.inverse.t[-1] - self.inverse.t[0]),
            "peak_torque_Nm": wheels(self.peak_torque_Nm),
            "rms_torque_Nm": wheels(self.rms_torque_Nm),
            "peak_speed_rad_s": wheels(self.peak_speed_rad_s),
            "peak_power_W": wheels(self.peak_power_W),
            "energy_per_m_J": self.energy_per_m_J,
            "max_adhesion_use": wheels(self.max_adhesion_use),
            "grip_ok": self.grip_ok,
            "grip_short_s": self.grip_short_s,
            "motor_ok": self.motor_ok,
            "motor_short_s": self.motor_short_s,
            "rms_current_A": wheels(self.rms_current_A),
            "peak_current_A": wheels(self.peak_current_A),
        }

    def _repr_html_(self) -> str:  # Jupyter's rich display (mecanum.display)
        from .display import html

        return html(self)

    def __repr__(self) -> str:  # one line, no arrays (mecanum.display)
        from .display import text

        return text(self)


def _intervals(t: np.ndarray, bad: np.ndarray) -> list[tuple[float, float]]:
    """Time intervals [s] where ``bad`` (n,) holds."""
    if not np.any(bad):
        return []
    edges = np.diff(np.concatenate([[0], bad.astype(np.int8), [0]]))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1) - 1
    return [(float(t[a]), float(t[b])) for a, b in zip(starts, ends)]


def _rms(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    return np.sqrt(trapezoid(x * x, t, axis=0) / (t[-1] - t[0]))


def size_motor(
    vehicle: Vehicle,
    surface: Surface,
    path: ReferencePath,
    *,
    speed_m_s: float,
    accel_m_s2: float,
    heading: Literal["fixed", "tangent"] = "fixed",
    payload_kg: float = 0.0,
    motor: Motor | None = None,
    dt_s: float = 1e-2,
) -> SizingResult:
    """Size the drive train for one rest-to-rest run along ``path`` (module docstring).

    Energy per metre is the electrical energy drawn (with a motor; regeneration counts
    back) or the wheels' mechanical work (without), over the path length [J/m].
    """
    veh = with_payload(vehicle, payload_kg)
    t, s, v, a = trapezoidal_profile(path.length_m, speed_m_s, accel_m_s2, dt_s)
    twist, rate = twist_along_path(path, t, s, v, a, heading)
    inv = inverse_dynamics(veh, surface, t, twist, rate, motor=motor)
    mech = inv.torques * inv.wheel_rates
    power = inv.power_W if motor is not None else mech
    energy = float(trapezoid(power.sum(axis=1), t))
    grip_bad = np.any(inv.adhesion_use > 1.0, axis=1)
    if motor is not None:
        motor_bad = np.any(inv.saturated, axis=1)
        motor_ok: bool | None = not bool(np.any(motor_bad))
        motor_short = _intervals(t, motor_bad)
        rms_i = _rms(t, inv.current_A)
        peak_i = np.max(np.abs(inv.current_A), axis=0)
    else:
        motor_ok, motor_short, rms_i, peak_i = None, [], None, None
    return SizingResult(
        inverse=inv,
        distance_m=float(path.length_m),
        peak_torque_Nm=np.max(np.abs(inv.torques), axis=0),
        rms_torque_Nm=_rms(t, inv.torques),
        peak_speed_rad_s=np.max(np.abs(inv.wheel_rates), axis=0),
        peak_power_W=np.max(np.abs(mech), axis=0),
        energy_per_m_J=energy / float(path.length_m),
        max_adhesion_use=np.max(inv.adhesion_use, axis=0),
        grip_ok=not bool(np.any(grip_bad)),
        grip_short_s=_intervals(t, grip_bad),
        motor_ok=motor_ok,
        motor_short_s=motor_short,
        rms_current_A=rms_i,
        peak_current_A=peak_i,
    )
