"""Steady-state travel: the torques that hold a twist, energy per metre, resistance share.

The paper's motivation (abstract: "operators are generally concerned about the vehicle's
efficiency") is the energy a Mecanum AGV spends. At a constant body twist nu the model
(see :mod:`mecanum.dynamics.kernel`)

    0 = B M - B_res M_res(nu) + omega (vy c_x - vx c_y) + a_ext

fixes the torques up to the null space of B (four wheels, three degrees of freedom); we take
the minimum-norm solution M* = B^+ (B_res M_res - coriolis - a_ext) (our choice: it is the
solution with the least copper loss in motors of equal torque constant). For the exact model
J^T M* = J^T M_res, so the motor power M*.phi_dot equals the rolling-resistance power: every
joule a steady run spends goes into rolling resistance (massless, frictionless rollers; the
roller bearings are not modelled). Energy per metre is that power over the speed [J/m].

For the paper's printed model the balance has no such structure; in particular its lateral
travel needs no torque at all (the resistance pattern of lateral rolling lies in the null
space of its B, erratum 3 of docs/design.md), which the tables report as it is.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..dynamics import kernel as K
from ..dynamics.layout import KERNEL_PARAMS, PackedRow
from ..dynamics.registry import get_model
from ..simulate import prepare
from ..surface import Surface
from ..vehicle import G_STANDARD, Vehicle

#: Travel directions as unit body-frame velocity directions (vx, vy).
DIRECTIONS: dict[str, tuple[float, float]] = {
    "forward": (1.0, 0.0),
    "lateral": (0.0, 1.0),
    "diagonal": (math.sqrt(0.5), math.sqrt(0.5)),
}

#: Common cruising speed of the efficiency comparison [m/s]. Our choice: 0.5 m/s, a typical
#: indoor AGV speed, below every preset's steady speed under 0.1 N m (paper section 3).
DEFAULT_SPEED_M_S = 0.5


@dataclass(frozen=True)
class SteadyState:
    """A vehicle at constant twist (SI units).

    Attributes:
        twist: (vx, vy, omega) [m/s, m/s, rad/s].
        torques_Nm: minimum-norm wheel torques that hold it [N m].
        wheel_rates: phi_dot [rad/s].
        resistance_Nm: rolling-resistance moments M_res [N m].
        residual: largest |nu_dot| left by the torques (0 if the twist can be held).
    """

    twist: np.ndarray
    torques_Nm: np.ndarray
    wheel_rates: np.ndarray
    resistance_Nm: np.ndarray
    residual: float

    @property
    def speed_m_s(self) -> float:
        """Speed of the centre of mass [m/s]."""
        return float(math.hypot(self.twist[0], self.twist[1]))

    @property
    def motor_power_W(self) -> float:
        """sum_i M_i phi_dot_i [W]."""
        return float(self.torques_Nm @ self.wheel_rates)

    @property
    def resistance_power_W(self) -> float:
        """sum_i M_res_i phi_dot_i [W]."""
        return float(self.resistance_Nm @ self.wheel_rates)

    @property
    def energy_per_metre_J_m(self) -> float:
        """Motor energy per metre travelled, motor power / speed [J/m]."""
        v = self.speed_m_s
        return self.motor_power_W / v if v > 0 else math.nan


def kernel_params(
    vehicle: Vehicle, surface: Surface, model: str = "exact", dt_s: float = 1e-3, **options
) -> np.ndarray:
    """The kernel parameter row of one vehicle (as :func:`mecanum.simulate.prepare`)."""
    return prepare(vehicle, surface, model, dt_s, **options)[1]


def _accel(params: np.ndarray, twist: np.ndarray, torques: np.ndarray) -> np.ndarray:
    s = np.zeros(6)
    s[3:] = twist
    ds = np.empty(6)
    K.deriv(s, np.ascontiguousarray(torques, dtype=float), params, ds)
    return ds[3:]


def steady_torques(
    vehicle: Vehicle,
    surface: Surface,
    twist: Sequence[float] | np.ndarray,
    model: str = "exact",
    dt_s: float = 1e-3,
    **options,
) -> SteadyState:
    """Minimum-norm torques that hold a constant body twist (module docstring) [N m].

    The resistance is evaluated with the kernel's regularised law at zero drive (a wheel
    that does not roll contributes no Coulomb moment). ``dt_s`` only sets the stiction band.
    """
    p = kernel_params(vehicle, surface, model, dt_s, **options)
    nu = np.asarray(twist, dtype=float)
    s = np.zeros(6)
    s[3:] = nu
    rates = np.empty(4)
    mres = np.empty(4)
    K.wheel_terms(s, np.zeros(4), p, rates, mres)
    named = PackedRow(KERNEL_PARAMS, p)
    b, b_res, cx, cy, a_ext = named.B, named.B_res, named.c_x, named.c_y, named.a_ext
    rhs = b_res @ mres - nu[2] * (nu[1] * cx - nu[0] * cy) - a_ext
    m = np.linalg.pinv(b, rcond=1e-12) @ rhs
    # residual with the regularised resistance at zero drive (the balance M* was solved for)
    res = b @ m - rhs
    return SteadyState(nu, m, rates, mres, float(np.max(np.abs(res))))


def steady_twist(
    vehicle: Vehicle,
    surface: Surface,
    torques_Nm: Sequence[float] | np.ndarray,
    guess: Sequence[float] | np.ndarray,
    model: str = "exact",
    dt_s: float = 1e-3,
    **options,
) -> np.ndarray | None:
    """The constant twist (vx, vy, omega) that constant torques hold [m/s, m/s, rad/s].

    Solves nu_dot(nu) = 0 (the kernel's right-hand side) from ``guess`` (e.g. the end of a
    run) by Newton steps of minimum norm (least squares on a central-difference Jacobian):
    a direction that the equations do not see (the printed model has no force against a
    lateral drift, so any vy holds) keeps the guess's value instead of wandering off, as a
    general-purpose root finder's may. None if it does not converge to |nu_dot| <= 1e-9.
    """
    p = kernel_params(vehicle, surface, model, dt_s, **options)
    m = np.asarray(torques_Nm, dtype=float)
    x = np.asarray(guess, dtype=float).copy()
    for _ in range(60):
        f = _accel(p, x, m)
        if np.max(np.abs(f)) <= 1e-13:
            break
        jac = np.empty((3, 3))
        for j in range(3):
            h = 1e-7 * (1.0 + abs(x[j]))
            e = np.zeros(3)
            e[j] = h
            jac[:, j] = (_accel(p, x + e, m) - _accel(p, x - e, m)) / (2.0 * h)
        x = x + np.linalg.lstsq(jac, -f, rcond=1e-10)[0]
    if not np.all(np.isfinite(x)) or np.max(np.abs(_accel(p, x, m))) > 1e-9:
        return None
    return x


def efficiency_cases(
    vehicles: Sequence[tuple[str, Vehicle]],
    surfaces: Sequence[Surface],
    models: Sequence[str],
    speed_m_s: float = DEFAULT_SPEED_M_S,
    directions: Sequence[str] = tuple(DIRECTIONS),
    dt_s: float = 1e-3,
) -> pd.DataFrame:
    """Steady travel at ``speed_m_s`` in each direction, per vehicle x surface x model.

    One row per case with the minimum-norm torques M_1..4 [N m], motor and resistance power
    [W], energy per metre [J/m], the specific resistance E / (m g d) [-] and the ratio of
    each direction's energy per metre to forward travel's (same vehicle, surface, model).
    Vehicles the printed model cannot describe (per-wheel angles) are skipped for it.
    """

    rows = []
    for label, veh in vehicles:
        for surf in surfaces:
            for model in models:
                if not get_model(model).supports(veh):
                    continue
                for dname in directions:
                    ux, uy = DIRECTIONS[dname]
                    st = steady_torques(
                        veh, surf, (speed_m_s * ux, speed_m_s * uy, 0.0), model, dt_s
                    )
                    row = {
                        "case": label,
                        "surface": surf.name,
                        "model": model,
                        "direction": dname,
                        "speed_m_s": speed_m_s,
                    }
                    for i, a in enumerate(veh.roller_angles_deg):
                        row[f"delta_{i + 1}_deg"] = float(a)
                    for i in range(4):
                        row[f"M_{i + 1}_Nm"] = float(st.torques_Nm[i])
                    e = st.energy_per_metre_J_m
                    row.update(
                        motor_power_W=st.motor_power_W,
                        resistance_power_W=st.resistance_power_W,
                        energy_per_metre_J_m=e,
                        specific_resistance=e / (veh.mass_kg * G_STANDARD),
                        steady_residual=st.residual,
                    )
                    rows.append(row)
    df = pd.DataFrame(rows)
    if df.empty:
        return df
    fwd = df[df.direction == "forward"].set_index(["case", "surface", "model"])[
        "energy_per_metre_J_m"
    ]
    key = list(zip(df.case, df.surface, df.model))
    df["ratio_to_forward"] = [
        r / fwd.get(k, math.nan) if fwd.get(k, 0.0) else math.nan
        for r, k in zip(df.energy_per_metre_J_m, key)
    ]
    return df


def forward_energy_per_metre_closed_form(
    vehicle: Vehicle, surface: Surface, speed_m_s: float
) -> float:
    """Forward travel, equal wheels: E/d = sum_i P_i (K v + F0) [J/m] (docs/design.md 3).

    Every wheel rolls at v and resists with (K v + F0) P R, at the rate v / R.
    """
    return float(np.sum(vehicle.loads_N) * surface.rolling_coefficient(speed_m_s))


def lateral_energy_per_metre_closed_form(
    vehicle: Vehicle, surface: Surface, speed_m_s: float
) -> float:
    """Lateral travel, equal roller angle d (exact kinematics): every wheel rolls at
    v tan d, so E/d = sum_i P_i (K v tan d + F0) tan d [J/m]."""
    t = math.tan(float(vehicle.roller_angles_rad[0]))
    return float(np.sum(vehicle.loads_N) * surface.rolling_coefficient(speed_m_s * t) * t)


# ---- the model ``slip``: steady states by Newton on its right-hand side -------------------
#: Directions of the slip efficiency table. Diagonal travel is left out: two of its wheels
#: do not roll, and their set-valued Coulomb stick has no smooth steady-state equation.
SLIP_DIRECTIONS = ("forward", "lateral")


def _newton(fun, x0: np.ndarray, tol: float = 1e-9, steps: int = 80) -> np.ndarray | None:
    """Root of ``fun`` (n -> n) from ``x0`` by damped Newton steps (central-difference
    Jacobian, minimum-norm step, halved while the residual grows); None unless
    max |fun| <= ``tol`` within ``steps``."""
    x = np.asarray(x0, dtype=float).copy()
    fx = fun(x)
    n = x.size
    for _ in range(steps):
        if not np.all(np.isfinite(fx)):
            return None
        if np.max(np.abs(fx)) <= tol:
            return x
        jac = np.empty((n, n))
        for j in range(n):
            h = 1e-7 * (1.0 + abs(x[j]))
            e = np.zeros(n)
            e[j] = h
            jac[:, j] = (fun(x + e) - fun(x - e)) / (2.0 * h)
        step = np.linalg.lstsq(jac, -fx, rcond=1e-12)[0]
        lam = 1.0
        while True:  # damped: the tanh laws are flat beyond a few v_c
            xn = x + lam * step
            fn = fun(xn)
            if (np.all(np.isfinite(fn)) and np.max(np.abs(fn)) < np.max(np.abs(fx))) or lam < 1e-4:
                break
            lam *= 0.5
        x, fx = xn, fn
    return x if np.all(np.isfinite(fx)) and np.max(np.abs(fx)) <= tol else None


def _slip_residual(vehicle: Vehicle, surface: Surface, dt_s: float):
    """(row, f): the slip parameter row and f(z, torques) = the seven velocity rows of
    ``slip_rhs`` at velocities z (7,) as generalised forces (m, m, I_C, J1 times the
    accelerations) [N, N m], so that the stiff wheel rows do not dominate."""
    from ..dynamics.slip import pack_slip, slip_rhs

    row = pack_slip(vehicle, surface, dt_s)
    scale = np.concatenate(
        [[vehicle.mass_kg, vehicle.mass_kg, vehicle.yaw_inertia_kgm2], vehicle.spin_inertias_kgm2]
    )
    x = np.zeros(10)

    def f(z: np.ndarray, torques: np.ndarray) -> np.ndarray:
        x[3:] = z
        return scale * slip_rhs(x, np.ascontiguousarray(torques, dtype=float), row)[3:]

    return row, f


def slip_steady_state(
    vehicle: Vehicle,
    surface: Surface,
    torques_Nm: Sequence[float] | np.ndarray,
    guess: Sequence[float] | np.ndarray,
    dt_s: float = 1e-3,
) -> np.ndarray | None:
    """The steady state (10,) of the model ``slip`` (pose zero; twist and wheel rates)
    that constant torques hold, from ``guess`` (10 numbers, e.g. the end of a run, or six:
    the wheels then roll without slip) [SI].

    Solves the seven velocity rows of the model's right-hand side ``slip_rhs`` = 0 by
    damped Newton steps, the residual measured as a generalised force (m, m, I_C, J1 times
    the accelerations); None unless it converges to 1e-9 N (N m). The wheels must roll:
    a stuck wheel's set-valued law has no smooth equation.
    """
    from ..dynamics.slip import initial_slip_state

    _, f = _slip_residual(vehicle, surface, dt_s)
    m = np.asarray(torques_Nm, dtype=float)
    z0 = initial_slip_state(vehicle, np.asarray(guess, dtype=float))[3:]
    z = _newton(lambda z: f(z, m), z0)
    return None if z is None else np.concatenate([np.zeros(3), z])


def slip_state_at_speed(
    vehicle: Vehicle,
    surface: Surface,
    torques_Nm: Sequence[float] | np.ndarray,
    twist: Sequence[float] | np.ndarray,
    dt_s: float = 1e-3,
) -> tuple[float, np.ndarray] | None:
    """The factor c on the torque pattern ``torques_Nm`` with which ``slip`` holds a
    steady travel at the speed of ``twist`` along its direction, and that steady state
    (10,): Newton on the seven velocity rows of the right-hand side plus the speed along
    the direction, from the no-slip state at ``twist`` and c = 1. None if it does not
    converge."""
    from ..dynamics.slip import initial_slip_state

    _, f = _slip_residual(vehicle, surface, dt_s)
    m = np.asarray(torques_Nm, dtype=float)
    nu = np.asarray(twist, dtype=float)
    v = float(math.hypot(nu[0], nu[1]))
    u = nu[:2] / v
    mass = vehicle.mass_kg

    def g(x: np.ndarray) -> np.ndarray:
        return np.concatenate([f(x[:7], x[7] * m), [mass * (u @ x[:2] - v)]])

    z0 = initial_slip_state(vehicle, np.concatenate([np.zeros(3), nu]))[3:]
    x = _newton(g, np.concatenate([z0, [1.0]]))
    if x is None:
        return None
    return float(x[7]), np.concatenate([np.zeros(3), x[:7]])


def slip_efficiency_cases(
    vehicles: Sequence[tuple[str, Vehicle]],
    surfaces: Sequence[Surface],
    speed_m_s: float = DEFAULT_SPEED_M_S,
    directions: Sequence[str] = SLIP_DIRECTIONS,
    dt_s: float = 1e-3,
    settle_s: float = 10.0,
) -> pd.DataFrame:
    """Steady travel of the model ``slip`` (default roller losses) in each direction, per
    vehicle x surface, two ways:

    * under the **same torques** M* with which the exact model holds ``speed_m_s`` (as the
      MuJoCo validation compares the models): ``same_torque_speed_m_s`` and
      ``speed_ratio_to_exact``;
    * at the **same speed**: the torques c M* (the exact model's pattern scaled by
      ``torque_scale``, found by bisection on the steady speed) with which ``slip`` holds
      ``speed_m_s``: columns ``M_1..4_Nm``, motor power and its split into rolling
      resistance, contact slip and roller losses [W], and ``energy_per_metre_J_m`` (motor
      power / speed) [J/m], comparable with :func:`efficiency_cases`'s rows.

    The same-torque case runs ``settle_s`` from the exact model's steady twist (wheels
    rolling without slip) on the compiled kernel, and :func:`slip_steady_state` polishes
    the end of that run; the same-speed solves start from the same-torque state.
    ``steady_converged`` is False where a Newton solve failed (the row then holds the
    run's end, or NaN).
    """
    from ..dynamics.slip import pack_slip, slip_outputs
    from ..simulate import simulate_batch

    jobs = []
    for label, veh in vehicles:
        for surf in surfaces:
            for dname in directions:
                ux, uy = DIRECTIONS[dname]
                nu = np.array([speed_m_s * ux, speed_m_s * uy, 0.0])
                st = steady_torques(veh, surf, nu, "exact", dt_s)
                jobs.append((label, veh, surf, dname, nu, st))
    if not jobs:
        return pd.DataFrame()
    n_steps = int(round(settle_s / dt_s))
    batch = simulate_batch(
        [j[1] for j in jobs],
        [j[2] for j in jobs],
        np.array([j[5].torques_Nm for j in jobs]),
        n_steps * dt_s,
        dt_s,
        model="slip",
        initial=np.array([np.concatenate([np.zeros(3), j[4]]) for j in jobs]),
        record_every=n_steps,
    )
    rows = []
    for (label, veh, surf, dname, nu, st), tr in zip(jobs, batch.trajectories):
        same = slip_steady_state(veh, surf, st.torques_Nm, tr.states[-1], dt_s)
        ok = same is not None
        s_same = same if ok else tr.states[-1]
        held = float(math.hypot(s_same[3], s_same[4]))
        solved = slip_state_at_speed(veh, surf, st.torques_Nm, nu, dt_s)
        scale, at_speed = solved if solved is not None else (math.nan, None)
        ok = ok and at_speed is not None
        torques = scale * st.torques_Nm
        state = at_speed if at_speed is not None else np.full(10, np.nan)
        out = slip_outputs(state[None], torques[None], pack_slip(veh, surf, dt_s))
        v = float(math.hypot(state[3], state[4]))
        p_motor = float(torques @ state[6:10])
        e = p_motor / v if v > 0 else math.nan
        row = {
            "case": label,
            "surface": surf.name,
            "model": "slip",
            "direction": dname,
            "speed_m_s": speed_m_s,
        }
        for i, a in enumerate(veh.roller_angles_deg):
            row[f"delta_{i + 1}_deg"] = float(a)
        for i in range(4):
            row[f"M_{i + 1}_Nm"] = float(torques[i])
        row.update(
            motor_power_W=p_motor,
            resistance_power_W=float(out["resistance_power"][0]),
            slip_power_W=float(out["slip_power"][0]),
            roller_power_W=float(out["roller_power"][0]),
            energy_per_metre_J_m=e,
            specific_resistance=e / (veh.mass_kg * G_STANDARD),
            steady_residual=0.0 if ok else math.nan,
            torque_scale=scale,
            same_torque_speed_m_s=held,
            speed_ratio_to_exact=held / speed_m_s,
            steady_converged=ok,
        )
        rows.append(row)
    return with_ratio_to_forward(pd.DataFrame(rows))


def with_ratio_to_forward(df: pd.DataFrame) -> pd.DataFrame:
    """``df`` with ``ratio_to_forward``: each row's energy per metre over forward travel's
    (same case, surface and model; NaN without a forward row)."""
    if df.empty:
        return df
    fwd = df[df.direction == "forward"].set_index(["case", "surface", "model"])[
        "energy_per_metre_J_m"
    ]
    key = list(zip(df.case, df.surface, df.model))
    df = df.copy()
    df["ratio_to_forward"] = [
        r / fwd.get(k, math.nan) if fwd.get(k, 0.0) else math.nan
        for r, k in zip(df.energy_per_metre_J_m, key)
    ]
    return df
