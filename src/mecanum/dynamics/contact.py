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

:func:`derived_signals` computes every recorded output of a run in two compiled passes
(:func:`.kernel.outputs_modes`, then :func:`_contact_pass`) that write the result arrays
directly: no numpy temporaries (for a long run, the page faults of fresh temporaries cost
more than the arithmetic). :func:`contact_forces` and :func:`adhesion_use` are the same
law on arrays, for callers with their own signals.
"""

from __future__ import annotations

import math

import numba as nb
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


@nb.njit(cache=True, error_model="numpy", nogil=True)
def _contact_pass(torques, held, jw, j1, r_cos, cos_d, s_sin_d, lim_lon, lim_lat, out):
    """The contact law of the module docstring along a run, in place, from the kernel's
    outputs (``out``: rates, resistance, accel, stuck_wheels, force (n, 4, 2), use). A
    sample held at rest (``held``) gets every wheel stuck, zero rates and accelerations
    first. The same arithmetic, in the same order, as :func:`contact_forces` and
    :func:`adhesion_use` (the wheel acceleration Jw a summed left to right)."""
    rates, mres, accel, stuck, force, use = out
    for n in range(torques.shape[0]):
        if held[n]:  # held at rest by the integrator: the body does not accelerate
            accel[n, 0] = 0.0
            accel[n, 1] = 0.0
            accel[n, 2] = 0.0
        for i in range(4):
            if held[n]:
                stuck[n, i] = True
                rates[n, i] = 0.0
            wacc = jw[i, 0] * accel[n, 0] + jw[i, 1] * accel[n, 1] + jw[i, 2] * accel[n, 2]
            lam = (torques[n, i] - mres[n, i] - j1[i] * wacc) / r_cos[i]
            f_long = lam * cos_d[i]
            f_lat = lam * s_sin_d[i]
            force[n, i, 0] = f_long
            force[n, i, 1] = f_lat
            u = f_long / lim_lon[i]
            w = f_lat / lim_lat[i]
            use[n, i] = math.sqrt(u * u + w * w)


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
    torques = np.ascontiguousarray(torques, dtype=float)
    out = (
        np.empty((n, 4)),  # wheel rates
        np.empty((n, 4)),  # resistance
        np.empty((n, 3)),  # accel
        np.empty((n, 4), dtype=bool),  # stuck wheels (outputs_modes writes every one)
        np.empty((n, 4, 2)),  # contact force
        np.empty((n, 4)),  # adhesion use
    )
    rates, mres, accel, wheels_stuck, force, use = out
    K.outputs_modes(np.ascontiguousarray(states), torques, params.row, *out[:4])
    delta = vehicle.roller_angles_rad
    cos_d = np.cos(delta)
    normal = vehicle.loads_N
    _contact_pass(
        torques,
        np.ascontiguousarray(stuck, dtype=np.bool_),
        *(
            np.ascontiguousarray(a, dtype=float)  # one compiled specialisation
            for a in (
                params.Jw,
                vehicle.spin_inertias_kgm2,
                vehicle.radii_m * cos_d,
                cos_d,
                vehicle.handedness * np.sin(delta),
                surface.adhesion_longitudinal * normal,
                surface.adhesion_lateral * normal,
            )
        ),
        out,
    )
    return {
        "accel": accel,
        "wheel_rates": rates,
        "resistance": mres,
        "stuck_wheels": wheels_stuck,
        "contact_force": force,
        "adhesion_use": use,
    }
