"""The model ``slip``: wheel spin rates as states, floor forces from the contact's slip.

Each wheel's spin rate phi_dot_i is a state; the floor force on a wheel follows from the
slip velocity of its contact point along the roller axis, v_s = gamma . (u - R phi_dot e_x)
(the roller rolls freely across that axis), through a regularised Coulomb law bounded by
the adhesion ellipse (theta_lon N, theta_lat N) cut along the roller axis:

    F_g = -F_max tanh(v_s / v_c),   F_max = N / sqrt((cos delta / theta_lon)^2
                                                     + (sin delta / theta_lat)^2)

Why this law: the floor data of this project (paper Table 3; ``mecanum identify``) give a
sliding-friction limit and nothing about the contact's elastic creep; a brush model (Pacejka,
*Tire and Vehicle Dynamics*, 3rd ed. 2012, ch. 3) would need a tread stiffness we cannot
source, and its slip ratio (v_s / wheel speed) is singular at standstill, where this
project's vehicles start and stop. The regularised Coulomb law needs one velocity scale v_c
(:class:`SlipLaw`, 1 mm/s, our choice) and tends to the set-valued Coulomb law as v_c -> 0;
the tanh form is the smooth Coulomb regularisation of Andersson, Soderberg & Bjorklund,
"Friction models for sliding dry, boundary and fluid lubricated contacts", Tribology
International 40 (2007) 580-587, eq. (3).

Rolling resistance of the wheel stays the project's law M_res = (K v + F0) P R at v = R
phi_dot, with the set-valued Coulomb stick per wheel. Roller losses (:class:`RollerLosses`,
illustrative defaults) resist the roller's spin. Equations, scheme and bounds: see
:mod:`.slip_kernel` and docs/slip.md.

Public API: :func:`pack_slip`, :func:`run_slip_batch`, :func:`slip_rhs`,
:func:`slip_outputs`, :func:`simulate_slip`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..drive import TorqueSchedule
from ..errors import UserInputError, require_positive
from ..surface import Surface
from ..vehicle import Vehicle
from .integrate import sample_times
from .kernel import torque_at_side
from .slip_kernel import WHEEL_TERMS, outputs_kernel, run_slip_batch, slip_deriv, wheel_terms
from .slip_params import (
    FIELDS,
    OFFSETS,
    SLIP_N_PARAMS,
    SLIP_STATE_DIM,
    SLIP_STATE_NAMES,
    RollerLosses,
    SlipLaw,
    field_view,
    friction_bound_N,
    no_slip_rates,
    pack_slip,
)

METHODS = ("rk4", "reference")

#: Right-hand-side evaluations allowed to one reference run: a guard that turns a stalled
#: adaptive integration (a wheel chattering at zero rate) into an error, not a hang (our
#: choice; the tests' runs need 1e4 - 2e5).
MAX_REFERENCE_EVALUATIONS = 500_000


def slip_rhs(state: np.ndarray, torques: np.ndarray, params_row: np.ndarray) -> np.ndarray:
    """State derivative (10,) of one vehicle at ``state`` (10,) under wheel torques (4,)
    [N m] (the model's continuous right-hand side, e.g. for scipy's solve_ivp)."""
    ds = np.empty(SLIP_STATE_DIM)
    wt = np.empty((4, WHEEL_TERMS))
    slip_deriv(
        np.ascontiguousarray(state, dtype=np.float64),
        np.ascontiguousarray(torques, dtype=np.float64),
        np.ascontiguousarray(params_row, dtype=np.float64),
        ds,
        wt,
    )
    return ds


def kinetic_energy(states: np.ndarray, params_row: np.ndarray) -> np.ndarray:
    """Kinetic energy of body and wheel spins [J], 1/2 m (vx^2 + vy^2) + 1/2 I_C omega^2
    + 1/2 sum J1 phi_dot^2, for states (..., 10)."""
    s = np.asarray(states, dtype=float)
    m = params_row[OFFSETS["mass"]]
    ic = params_row[OFFSETS["yaw_inertia"]]
    j1 = field_view(params_row, "spin_inertia")
    return 0.5 * (
        m * (s[..., 3] ** 2 + s[..., 4] ** 2)
        + ic * s[..., 5] ** 2
        + np.sum(j1 * s[..., 6:10] ** 2, axis=-1)
    )


def slip_outputs(
    states: np.ndarray, torques: np.ndarray, params_row: np.ndarray
) -> dict[str, np.ndarray]:
    """Per-sample signals of a recorded run of one vehicle (states (n, 10), torques (n, 4)).

    Returns (SI units): ``contact_force`` (n, 4, 2) floor force on each wheel along and
    across its rolling direction (body x, y) [N]; ``slip_velocity`` (n, 4) v_s along the
    roller axis and ``roller_velocity`` (n, 4) v_r across it [m/s]; ``friction_force`` and
    ``roller_force`` (n, 4) [N] along / across the roller axis; ``friction_use`` (n, 4)
    |F_g| / G, G the room the adhesion ellipse leaves along the roller axis beside the
    roller force (G = F_max for lossless rollers; <= 1 by the law); ``adhesion_use`` (n, 4)
    the total force against the adhesion ellipse, hypot(F_x / theta_lon N, F_y /
    theta_lat N) (<= 1 too); ``resistance`` (n, 4)
    rolling-resistance moments (the holding moment of a stuck wheel) [N m]; ``stuck``
    (n, 4) bool; ``wheel_accel`` (n, 4) [rad/s^2]; ``accel`` (n, 3) body-frame d(twist)/dt;
    powers [W]: ``motor_power`` sum M phi_dot, ``resistance_power`` sum M_res phi_dot,
    ``slip_power`` -sum F_g v_s, ``roller_power`` -sum F_n v_r (each >= 0 but the motor's);
    ``kinetic_energy`` (n,) [J]. Energy rate: dKE/dt = motor - resistance - slip - roller.
    """
    s = np.ascontiguousarray(states, dtype=np.float64)
    # writeable (a broadcast view is read-only, and would compile the kernel a second time)
    m = np.require(np.broadcast_to(torques, (s.shape[0], 4)), np.float64, ["C", "W"])
    p = np.ascontiguousarray(params_row, dtype=np.float64)
    n = s.shape[0]
    wheel = np.empty((n, 4, WHEEL_TERMS))
    accel = np.empty((n, 3))
    outputs_kernel(s, m, p, wheel, accel)
    fx, fy = wheel[:, :, 4], wheel[:, :, 5]
    rates = s[:, 6:10]
    return {
        "contact_force": np.stack([fx, fy], axis=-1),
        "slip_velocity": wheel[:, :, 0],
        "roller_velocity": wheel[:, :, 1],
        "friction_force": wheel[:, :, 2],
        "roller_force": wheel[:, :, 3],
        "friction_use": np.abs(wheel[:, :, 2])
        / np.where(wheel[:, :, 10] > 0, wheel[:, :, 10], 1.0),
        "adhesion_use": np.hypot(
            fx / field_view(p, "adhesion_lon"), fy / field_view(p, "adhesion_lat")
        ),
        "resistance": wheel[:, :, 6],
        "stuck": wheel[:, :, 8] > 0.5,
        "wheel_accel": wheel[:, :, 7],
        "accel": accel,
        "motor_power": np.sum(m * rates, axis=1),
        "resistance_power": np.sum(wheel[:, :, 6] * rates, axis=1),
        "slip_power": -np.sum(wheel[:, :, 2] * wheel[:, :, 0], axis=1),
        "roller_power": -np.sum(wheel[:, :, 3] * wheel[:, :, 1], axis=1),
        "kinetic_energy": kinetic_energy(s, p),
    }


def initial_slip_state(
    vehicle: Vehicle, initial: np.ndarray | Sequence[float] | None
) -> np.ndarray:
    """A state (10,) from None (at rest at the origin), six numbers (X, Y, psi, vx, vy,
    omega; the wheels then roll without slip) or ten (with phi_dot_1..4)."""
    if initial is None:
        return np.zeros(SLIP_STATE_DIM)
    s = np.asarray(initial, dtype=float).ravel()
    if s.size == 6 and np.all(np.isfinite(s)):
        return np.concatenate([s, no_slip_rates(vehicle, s[3:6])])
    if s.size == SLIP_STATE_DIM and np.all(np.isfinite(s)):
        return s.copy()
    raise UserInputError(
        "initial", s.tolist(), "6 finite numbers (X, Y, psi, vx, vy, omega) or 10 (+ phi_dot_1..4)"
    )


def _steps(duration_s: float, dt_s: float) -> int:
    require_positive("duration_s", duration_s)
    require_positive("dt_s", dt_s)
    if dt_s > 0.05:
        raise UserInputError("dt_s", dt_s, "0 < dt_s <= 0.05 (our bound)")
    n = int(round(duration_s / dt_s))
    if n < 1 or abs(n * dt_s - duration_s) > 1e-9 * max(1.0, duration_s):
        raise UserInputError("duration_s", duration_s, f"a whole multiple of dt_s = {dt_s}")
    return n


def reference_slip(
    s0: np.ndarray,
    t_eval: np.ndarray,
    schedule: TorqueSchedule,
    params_row: np.ndarray,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    method: str = "DOP853",
) -> np.ndarray:
    """Adaptive solution of :func:`slip_rhs` (scipy ``solve_ivp``), integrated between the
    schedule's knots so that kinks in the input fall on segment ends; states at t_eval.

    The set-valued stick is that of :func:`slip_rhs`: a wheel at exactly zero rate stays
    there while it can be held. A wheel that rolls down to zero during the run is not
    caught (an adaptive integrator steps around the switch): use it for runs in which the
    wheels keep rolling, as the tests do.
    """
    from scipy.integrate import solve_ivp

    knots = schedule.times_s
    m_knots = np.ascontiguousarray(schedule.torques_Nm)
    p = np.ascontiguousarray(params_row, dtype=np.float64)
    t0, t1 = float(t_eval[0]), float(t_eval[-1])
    bounds = sorted({t0, t1, *[float(k) for k in knots if t0 < k < t1]})
    out = np.empty((t_eval.size, SLIP_STATE_DIM))
    y = np.asarray(s0, dtype=float).copy()
    wt = np.empty((4, WHEEL_TERMS))
    m = np.empty(4)
    calls = [0]
    for a, b in zip(bounds[:-1], bounds[1:]):

        def rhs(t, z, b=b):
            calls[0] += 1
            if calls[0] > MAX_REFERENCE_EVALUATIONS:
                raise RuntimeError(
                    f"reference stalled at t = {t:.6g} s after {calls[0]} evaluations "
                    "(a wheel rolling through zero rate? see reference_slip)"
                )
            # inside [a, b] the schedule is linear; at b take its left limit (a step at a
            # knot belongs to the next segment)
            torque_at_side(t, knots, m_knots, 0, t >= b, m)
            ds = np.empty(SLIP_STATE_DIM)
            slip_deriv(z, m, p, ds, wt)
            return ds

        sol = solve_ivp(rhs, (a, b), y, method=method, rtol=rtol, atol=atol, dense_output=True)
        if not sol.success:
            raise RuntimeError(f"reference integration failed at t = {sol.t[-1]:.6g} s")
        sel = (t_eval >= a) & (t_eval <= b)
        out[sel] = sol.sol(t_eval[sel]).T
        y = sol.y[:, -1].copy()
    return out


def simulate_slip(
    vehicle: Vehicle,
    surface: Surface,
    torques_or_schedule: Any,
    duration_s: float,
    dt_s: float = 1e-3,
    initial: np.ndarray | Sequence[float] | None = None,
    losses: RollerLosses | None = None,
    method: str = "rk4",
    *,
    law: SlipLaw | None = None,
    record_every: int = 1,
    rtol: float = 1e-10,
    atol: float = 1e-12,
) -> dict[str, Any]:
    """Simulate one vehicle with the model ``slip``.

    Args:
        vehicle, surface: parameters; ``losses`` the roller losses (default: illustrative
            :class:`RollerLosses`; ``RollerLosses.none()`` for lossless rollers); ``law``
            the friction law's scale (:class:`SlipLaw`).
        torques_or_schedule: four torques [N m] or a :class:`TorqueSchedule`.
        duration_s, dt_s: run length and step [s] (duration a whole multiple of dt).
        initial: see :func:`initial_slip_state`.
        method: "rk4" (the compiled fixed-step kernel; for this model the implicit
            scheme of :mod:`.slip_kernel`, the name shared with the other models) or
            "reference" (scipy DOP853 of :func:`slip_rhs` at rtol / atol; slow: the law is
            stiff, for verification).

    Returns a dict: ``t`` (n,), ``states`` (n, 10), ``pose``, ``twist``, ``wheel_rates``,
    ``torques`` (n, 4), ``stuck`` (n, 4) (wheel held at zero rate in the step that ended at
    the sample; at sample 0 the state's own test), every signal of :func:`slip_outputs`,
    ``params`` (the packed row), ``method``, ``dt_s``.
    """
    if method not in METHODS:
        raise UserInputError("method", method, f"one of {METHODS}")
    n_steps = _steps(duration_s, dt_s)
    if record_every < 1 or n_steps % record_every:
        raise UserInputError("record_every", record_every, f"a divisor of the {n_steps} steps")
    if isinstance(torques_or_schedule, TorqueSchedule):
        schedule = torques_or_schedule
    elif callable(torques_or_schedule):
        raise UserInputError(
            "drive", "a callable", "four torques or a TorqueSchedule for model 'slip'"
        )
    else:
        schedule = TorqueSchedule.constant(np.asarray(torques_or_schedule, dtype=float))
    if schedule.batch_size != 1:
        raise UserInputError(
            "drive", f"batch of {schedule.batch_size}", "one schedule for one vehicle"
        )
    params = pack_slip(vehicle, surface, dt_s, losses, law=law)
    s0 = initial_slip_state(vehicle, initial)
    t = sample_times(n_steps, dt_s, record_every)
    torques = schedule.at(t)[0]
    wt = np.empty((4, WHEEL_TERMS))
    wheel_terms(s0, np.array(torques[0]), params, wt)  # writeable: one specialisation
    stuck0 = wt[:, 8] > 0.5
    if method == "rk4":
        states, stuck = run_slip_batch(
            s0[None],
            0.0,
            dt_s,
            n_steps,
            record_every,
            schedule.times_s,
            schedule.torques_Nm,
            params[None],
        )
        states = states[:, 0]
        stuck = np.concatenate([stuck0[None], stuck[:, 0]], axis=0)
    else:
        states = reference_slip(s0, t, schedule, params, rtol, atol)
        stuck = slip_outputs(states, torques, params)["stuck"]
    out: dict[str, Any] = {
        "t": t,
        "states": states,
        "pose": states[:, :3],
        "twist": states[:, 3:6],
        "wheel_rates": states[:, 6:10],
        "torques": torques,
        "stuck": stuck,
    }
    sig = slip_outputs(states, torques, params)
    sig.pop("stuck")
    out.update(sig)
    out.update({"params": params, "method": method, "dt_s": dt_s})
    return out


__all__ = [
    "FIELDS",
    "METHODS",
    "OFFSETS",
    "SLIP_N_PARAMS",
    "SLIP_STATE_DIM",
    "SLIP_STATE_NAMES",
    "RollerLosses",
    "SlipLaw",
    "field_view",
    "friction_bound_N",
    "initial_slip_state",
    "kinetic_energy",
    "no_slip_rates",
    "pack_slip",
    "reference_slip",
    "run_slip_batch",
    "simulate_slip",
    "slip_outputs",
    "slip_rhs",
]
