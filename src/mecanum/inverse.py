"""Inverse dynamics: the wheel torques a desired motion needs (exact model, docs/models.md).

The exact planar model (README "The models") reads, in the body frame,

    M_gen nu_dot = J^T (M - M_res) + m omega (vy, -vx, 0),
    M_gen = diag(m, m, I_C) + J^T diag(J1) J.

For a desired twist nu(t) and its rate nu_dot(t), the torques must satisfy the three
equations J^T (M - M_res) = b with b = M_gen nu_dot - m omega (vy, -vx, 0); four torques and
three equations leave one direction free, the null space n of J^T (for the symmetric layout
at equal roller angles n ~ (1, -1, -1, 1): the wheels pressing against each other). We take
the minimum-norm drive part (equal sharing in that null space, our choice: it is the least
squared torque, i.e. the least copper loss for equal motors), and add each wheel's rolling
resistance at its own rolling speed:

    M = J^T+ b + M_res(v),   v_i = R_i (J nu)_i,   M_res_i = (K v_i + F0 sgn v_i) P_i R_i.

At a wheel that is at rest (v_i = 0) the Coulomb part is set-valued; we take it in the
direction the wheel is being driven, sgn((J^T+ b)_i), so that a start from rest is given its
breakaway moment (our choice; any value in [-F0 P R, F0 P R] holds a wheel that stays at rest).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .dynamics.contact import adhesion_use, contact_forces
from .dynamics.exact import mass_matrix
from .errors import UserInputError
from .kinematics import jacobian
from .motor import Motor
from .surface import Surface
from .vehicle import Vehicle


@dataclass(frozen=True)
class InverseDynamics:
    """Torques and what they cost along a desired motion (arrays with the sample axis first).

    t (n,) [s]; twist, twist_rate (n, 3) [m/s, m/s, rad/s; m/s^2, m/s^2, rad/s^2]; wheel_rates,
    wheel_accels (n, 4) [rad/s, rad/s^2]; torques, resistance (n, 4) [N m]; contact_force
    (n, 4, 2) the floor force on each wheel along and across its rolling direction [N];
    adhesion_use (n, 4) (elliptic, 1 = at the grip limit); with a motor also current_A,
    voltage_V, power_W, copper_loss_W (n, 4) and saturated (n, 4) (outside the motor's
    torque-speed or current limit).
    """

    t: np.ndarray
    twist: np.ndarray
    twist_rate: np.ndarray
    wheel_rates: np.ndarray
    wheel_accels: np.ndarray
    torques: np.ndarray
    resistance: np.ndarray
    contact_force: np.ndarray
    adhesion_use: np.ndarray
    vehicle: Vehicle
    surface: Surface
    motor: Motor | None = None
    current_A: np.ndarray | None = None
    voltage_V: np.ndarray | None = None
    power_W: np.ndarray | None = None
    copper_loss_W: np.ndarray | None = None
    saturated: np.ndarray | None = None

    def to_dataframe(self) -> pd.DataFrame:
        """One row per sample; columns with unit suffixes (``M_1_Nm``, ``phi_dot_1_rad_s``)."""
        from . import columns as C

        cols: dict[str, np.ndarray] = {C.T: self.t}
        for j, name in enumerate(C.TWIST):
            cols[name] = self.twist[:, j]
        per_wheel = {
            C.WHEEL_RATES: self.wheel_rates,
            C.TORQUES: self.torques,
            C.RESISTANCE: self.resistance,
            C.ADHESION_USE: self.adhesion_use,
        }
        if self.motor is not None:
            per_wheel |= {
                C.CURRENTS: self.current_A,
                C.VOLTAGES: self.voltage_V,
                C.POWERS: self.power_W,
                C.SATURATED: self.saturated,
            }
        for names, arr in per_wheel.items():
            for i in range(4):
                cols[names[i]] = arr[:, i]
        return pd.DataFrame(cols)

    def _repr_html_(self) -> str:  # Jupyter's rich display (mecanum.display)
        from .display import html

        return html(self)

    def __repr__(self) -> str:  # one line, no arrays (mecanum.display)
        from .display import text

        return text(self)


def inverse_dynamics(
    vehicle: Vehicle,
    surface: Surface,
    t: Sequence[float] | np.ndarray,
    twist: np.ndarray,
    twist_rate: np.ndarray | None = None,
    *,
    motor: Motor | None = None,
) -> InverseDynamics:
    """Wheel torques [N m] for a desired body twist nu(t) (module docstring for the law).

    Args:
        vehicle, surface: parameters (a preset name is not accepted here: pass values).
        t: sample times (n,) [s], increasing.
        twist: (n, 3) desired (vx, vy, omega) [m/s, m/s, rad/s], or (3,) held constant.
        twist_rate: (n, 3) its time derivative; by default from ``twist`` by second-order
            finite differences (np.gradient), exact for a twist linear in time.
        motor: optional :class:`~mecanum.motor.Motor` (the same on every wheel): adds the
            current, voltage, power and whether each sample lies outside its limits.
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2 or not np.all(np.diff(t) > 0):
        raise UserInputError("t", f"array of shape {t.shape}", "at least two increasing times")
    nu = np.broadcast_to(np.asarray(twist, dtype=float), (t.size, 3)).copy()
    if twist_rate is None:
        nu_dot = np.gradient(nu, t, axis=0, edge_order=2) if t.size > 2 else np.zeros_like(nu)
    else:
        nu_dot = np.broadcast_to(np.asarray(twist_rate, dtype=float), (t.size, 3)).copy()
    if not (np.all(np.isfinite(nu)) and np.all(np.isfinite(nu_dot))):
        raise UserInputError("twist", "non-finite values", "finite numbers")
    j = jacobian(vehicle)
    m = vehicle.mass_kg
    vx, vy, om = nu[:, 0], nu[:, 1], nu[:, 2]
    coriolis = m * np.stack([om * vy, -om * vx, np.zeros_like(om)], axis=1)
    b = nu_dot @ mass_matrix(vehicle).T - coriolis
    drive = b @ np.linalg.pinv(j.T).T  # minimum-norm solution of J^T M = b
    rates = nu @ j.T
    accels = nu_dot @ j.T
    v = rates * vehicle.radii_m
    pr = vehicle.loads_N * vehicle.radii_m
    sgn = np.where(v != 0.0, np.sign(v), np.sign(drive))
    mres = (surface.rolling_K_s_per_m * v + surface.rolling_F0 * sgn) * pr
    torques = drive + mres
    f_long, f_lat = contact_forces(torques, mres, accels, vehicle)
    force = np.stack([f_long, f_lat], axis=-1)
    use = adhesion_use(f_long, f_lat, vehicle, surface)
    extra: dict[str, np.ndarray] = {}
    if motor is not None:
        el = motor.electrical(torques, rates)
        lo, hi = motor.torque_limits(rates)
        tol = 1e-9 * max(1.0, float(np.max(np.abs(torques))))
        extra = {
            "current_A": el["current_A"],
            "voltage_V": el["voltage_V"],
            "power_W": el["power_W"],
            "copper_loss_W": el["copper_loss_W"],
            "saturated": (torques > hi + tol) | (torques < lo - tol),
        }
    return InverseDynamics(
        t=t,
        twist=nu,
        twist_rate=nu_dot,
        wheel_rates=rates,
        wheel_accels=accels,
        torques=torques,
        resistance=mres,
        contact_force=force,
        adhesion_use=use,
        vehicle=vehicle,
        surface=surface,
        motor=motor,
        **extra,
    )
