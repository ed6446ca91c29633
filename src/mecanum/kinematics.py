"""Mecanum kinematics (docs/design.md section 2; paper eqs. 4-10).

No slip along the roller axis gives, for wheel i at (x_i, y_i) with radius R_i,

    R_i phi_dot_i = vx - omega y_i + s_i tan(delta_i) (vy + omega x_i)

i.e. phi_dot = J nu, J of shape (4, 3). All functions take arrays in SI units and broadcast
over leading batch dimensions.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .vehicle import Vehicle, VehicleArrays, stack_vehicles

#: Wheel-torque sign patterns (M_1..M_4) of the elementary motions of the standard "O"
#: layout (handedness s = (-1, +1, +1, -1), docs/design.md 2): equal-magnitude torques in this
#: pattern drive the vehicle forward, to the left, counter-clockwise, or along the
#: forward-left diagonal (wheels 1 and 4 idle).
PATTERNS: dict[str, tuple[float, float, float, float]] = {
    "forward": (1.0, 1.0, 1.0, 1.0),
    "lateral": (-1.0, 1.0, 1.0, -1.0),
    "yaw": (-1.0, 1.0, -1.0, 1.0),
    "diagonal": (0.0, 1.0, 1.0, 0.0),
}


def jacobian(vehicle: Vehicle) -> np.ndarray:
    """Wheel-rate Jacobian J (4 x 3) [rad/m, rad/m, rad/rad]: phi_dot = J (vx, vy, omega).

    Row i: (1, s_i t_i, -y_i + s_i t_i x_i) / R_i with t_i = tan(delta_i) (docs/design.md 2).
    For equal delta it is (1/R) [[1, -t, -L], [1, t, L], [1, t, -L], [1, -t, L]],
    L = l + rho t (paper eq. 7; eq. 8's "rho cos + l sin" is erratum 2).
    """
    return jacobians([vehicle])[0]


def jacobians(vehicles: Sequence[Vehicle] | VehicleArrays) -> np.ndarray:
    """:func:`jacobian` of N vehicles at once (N, 4, 3), vectorised over the vehicles
    (a list, or their :class:`~mecanum.vehicle.VehicleArrays`)."""
    va = stack_vehicles(vehicles)
    pos = va.positions_m  # (N, 4, 2)
    t = va.handedness * np.tan(va.roller_angles_rad)
    rows = np.stack([np.ones_like(t), t, -pos[:, :, 1] + t * pos[:, :, 0]], axis=2)
    return rows / va.radii_m[:, :, None]


def paper_jacobian(vehicle: Vehicle) -> np.ndarray:
    """The Jacobian as the paper prints it (eqs. 8, 16), yaw lever rho cos d + l sin d.

    Row i: (1, a_i tan d, c_i (rho cos d + l sin d) / cos d) / R with a = (-1, 1, 1, -1)
    and c = (-1, 1, -1, 1). Needs equal roller angles and the symmetric layout.
    """
    d = float(vehicle.roller_angles_rad[0])
    rho = abs(vehicle.wheels[0].x_m)
    l_ = abs(vehicle.wheels[0].y_m)
    lever = (rho * np.cos(d) + l_ * np.sin(d)) / np.cos(d)
    a = np.array([-1.0, 1.0, 1.0, -1.0])
    c = np.array([-1.0, 1.0, -1.0, 1.0])
    rows = np.stack([np.ones(4), a * np.tan(d), c * lever], axis=1)
    return rows / vehicle.radii_m[:, None]


def inverse(vehicle: Vehicle, twist: np.ndarray) -> np.ndarray:
    """Wheel rates phi_dot [rad/s] from body twist nu = (vx, vy, omega) [m/s, m/s, rad/s].

    ``twist`` has shape (..., 3); the result (..., 4).
    """
    return np.asarray(twist, dtype=float) @ jacobian(vehicle).T


def forward(vehicle: Vehicle, wheel_rates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Body twist from wheel rates by least squares, and the incompatibility residual.

    Returns (nu, residual): nu = J^+ phi_dot of shape (..., 3) [m/s, m/s, rad/s] and
    residual = phi_dot - J nu of shape (..., 4) [rad/s]. A zero residual means the four
    rates are compatible (for the symmetric layout: phi1 + phi2 = phi3 + phi4, paper eq. 9);
    a non-zero one measures the roller slip the rates would need. At delta = 0 (omni wheels)
    vy does not reach the wheels; the minimum-norm solution reports vy = 0.
    """
    j = jacobian(vehicle)
    pinv = np.linalg.pinv(j, rcond=1e-10)
    rates = np.asarray(wheel_rates, dtype=float)
    nu = rates @ pinv.T
    return nu, rates - nu @ j.T


def compatibility_residual(vehicle: Vehicle, wheel_rates: np.ndarray) -> np.ndarray:
    """Norm of the incompatibility residual of :func:`forward` [rad/s], shape (...)."""
    return np.linalg.norm(forward(vehicle, wheel_rates)[1], axis=-1)


def body_to_world(psi: np.ndarray, twist: np.ndarray) -> np.ndarray:
    """World velocity (X_dot, Y_dot, psi_dot) from yaw psi [rad] and body twist (paper eq. 10).

    X_dot = vx cos psi - vy sin psi, Y_dot = vx sin psi + vy cos psi, psi_dot = omega.
    """
    twist = np.asarray(twist, dtype=float)
    c, s = np.cos(psi), np.sin(psi)
    vx, vy, om = twist[..., 0], twist[..., 1], twist[..., 2]
    return np.stack([vx * c - vy * s, vx * s + vy * c, om], axis=-1)


def world_to_body(psi: np.ndarray, world_velocity: np.ndarray) -> np.ndarray:
    """Inverse of :func:`body_to_world`: body twist from (X_dot, Y_dot, psi_dot)."""
    w = np.asarray(world_velocity, dtype=float)
    c, s = np.cos(psi), np.sin(psi)
    xd, yd, om = w[..., 0], w[..., 1], w[..., 2]
    return np.stack([xd * c + yd * s, -xd * s + yd * c, om], axis=-1)


def integrate_pose(t: np.ndarray, twist: np.ndarray, pose0: np.ndarray | None = None) -> np.ndarray:
    """World pose (X, Y, psi) from sampled body twists (paper eq. 10).

    Yaw by the trapezoid rule; within each interval the twist is taken as linear and the
    world velocity integrated with the midpoint heading (second-order accurate). For
    simulation, use :func:`mecanum.simulate.simulate`, which integrates the pose exactly
    with the dynamics; this is for measured or commanded twists.
    """
    t = np.asarray(t, dtype=float)
    nu = np.asarray(twist, dtype=float)
    pose = np.zeros((t.size, 3))
    pose[0] = np.zeros(3) if pose0 is None else pose0
    for k in range(1, t.size):
        h = t[k] - t[k - 1]
        nu_mid = 0.5 * (nu[k] + nu[k - 1])
        psi_mid = pose[k - 1, 2] + 0.5 * h * nu_mid[2]
        pose[k] = pose[k - 1] + h * body_to_world(psi_mid, nu_mid)
    return pose
