"""Contact physics of the no-slip models: the floor force each wheel needs, and its use of
the adhesion available (docs/design.md 3, "Grip").

Massless rollers that turn freely about their axes can only be pushed along the roller
axis gamma_i = (cos delta_i, s_i sin delta_i) (wheel frame: along, across the rolling
direction). The spin balance of wheel i, J1 phi_ddot = M - M_res - R lambda cos delta,
gives the magnitude of that force,

    lambda_i = (M_i - M_res_i - J1_i phi_ddot_i) / (R_i cos delta_i),

so F_long = lambda cos delta, F_lat = lambda s sin delta [N]. Against the elliptic adhesion
limit theta_lon N, theta_lat N its use is

    use_i = hypot(F_long / (theta_lon N_i), F_lat / (theta_lat N_i)),

and use > 1 marks where the no-slip model stops being valid (the wheel would slip).
"""

from __future__ import annotations

import numpy as np

from ..surface import Surface
from ..vehicle import Vehicle
from . import kernel as K
from .layout import PackedRow


def contact_forces(
    torques: np.ndarray,
    resistance: np.ndarray,
    wheel_acc: np.ndarray,
    vehicle: Vehicle,
) -> tuple[np.ndarray, np.ndarray]:
    """(F_long, F_lat) (n, 4) [N] each wheel needs from the floor (module docstring) from
    torques and resistance moments (n, 4) [N m] and wheel accelerations (n, 4) [rad/s^2]."""
    delta = vehicle.roller_angles_rad
    cos_d = np.cos(delta)
    lam = (torques - resistance - vehicle.spin_inertias_kgm2 * wheel_acc) / (
        vehicle.radii_m * cos_d
    )
    return lam * cos_d, lam * (vehicle.handedness * np.sin(delta))


def adhesion_use(f_long: np.ndarray, f_lat: np.ndarray, vehicle: Vehicle, surface: Surface):
    """Use of the elliptic adhesion limit (module docstring) [-], shape of the forces."""
    normal = vehicle.loads_N
    u = f_long / (surface.adhesion_longitudinal * normal)
    w = f_lat / (surface.adhesion_lateral * normal)
    return np.sqrt(u * u + w * w)  # not np.hypot: 10x its speed; no overflow at these sizes


def derived_signals(
    states: np.ndarray,
    torques: np.ndarray,
    stuck: np.ndarray,
    params: PackedRow,
    vehicle: Vehicle,
    surface: Surface,
) -> dict[str, np.ndarray]:
    """Wheel rates, resistance (the holding moment for a stuck wheel), accelerations,
    per-wheel stuck flags, contact forces and adhesion use along a recorded run of one
    vehicle (states (n, 6), torques (n, 4), stuck (n,) vehicle held at rest)."""
    n = states.shape[0]
    row = params.row
    torques = np.ascontiguousarray(torques, dtype=float)
    rates = np.empty((n, 4))
    mres = np.empty((n, 4))
    accel = np.empty((n, 3))
    wheels_stuck = np.zeros((n, 4), dtype=bool)
    K.outputs_modes(np.ascontiguousarray(states), torques, row, rates, mres, accel, wheels_stuck)
    if np.any(stuck):
        # Held at rest by the integrator: every wheel stuck, the body does not accelerate.
        wheels_stuck[stuck] = True
        rates[stuck] = 0.0
        accel[stuck] = 0.0
    wheel_acc = accel @ params.Jw.T
    f_long, f_lat = contact_forces(torques, mres, wheel_acc, vehicle)
    return {
        "accel": accel,
        "wheel_rates": rates,
        "resistance": mres,
        "stuck_wheels": wheels_stuck,
        "contact_force": np.stack([f_long, f_lat], axis=-1),
        "adhesion_use": adhesion_use(f_long, f_lat, vehicle, surface),
    }
