"""Simulation entry points and the self-describing :class:`Trajectory`.

* :func:`simulate` - one vehicle; fixed-step RK4 (compiled) or an adaptive high-accuracy
  reference (scipy ``solve_ivp``, DOP853) that the tests use to check the RK4 kernel.
* :func:`simulate_batch` - N vehicles (different parameters, surfaces, torques) in one call
  to the same compiled kernel: a sweep and a Monte Carlo study are the same code as one run.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .drive import Controller, TorqueSchedule, as_drive
from .dynamics import kernel as K
from .dynamics import model_form, slope_force
from .dynamics.exact import mass_matrix
from .dynamics.model import FormFacts, ModelForm, form_facts, pack, stiction_band
from .errors import UserInputError, require_positive
from .io import atomic_write_bytes, atomic_write_text
from .surface import Surface
from .vehicle import Vehicle

METHODS = ("rk4", "reference")

#: Bound on re-entries into the stiction band per reference run: a guard that turns a
#: stalled reference into an error instead of a hang (our choice).
MAX_EVENT_HOPS = 10_000

#: Columns of ``trajectory.csv`` (SI units: s, m, rad, m/s, rad/s, N m, N).
BASE_COLUMNS = ["t", "X", "Y", "psi", "vx", "vy", "omega"]


@dataclass(frozen=True)
class Trajectory:
    """Result of one simulated vehicle; every array has the sample axis first.

    Attributes (SI): t (n,) [s]; pose (n, 3) (X [m], Y [m], psi [rad]); twist (n, 3)
    (vx, vy [m/s], omega [rad/s]); torques (n, 4) [N m]; stuck (n,) whether the vehicle was
    held at rest by static resistance. Derived on first use (and cached): accel (n, 3)
    body-frame d(twist)/dt; wheel_rates (n, 4) [rad/s]; resistance (n, 4) rolling-resistance
    moments [N m]; contact_force (n, 4, 2) the floor force each wheel demands, along and
    across its rolling direction [N]; adhesion_use (n, 4) that demand over the adhesion limit
    theta N (elliptic: (Fx / theta_lon N)^2 + (Fy / theta_lat N)^2 = use^2).
    """

    t: np.ndarray
    pose: np.ndarray
    twist: np.ndarray
    torques: np.ndarray
    stuck: np.ndarray
    params: np.ndarray
    model: str
    vehicle: Vehicle
    surface: Surface
    dt_s: float
    method: str
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def stiction_band_m_s(self) -> float:
        """The stiction band v_eps used [m/s] (see :mod:`mecanum.dynamics.kernel`)."""
        return float(self.params[K.IEPS])

    @functools.cached_property
    def _derived(self) -> dict[str, np.ndarray]:
        states = np.ascontiguousarray(np.concatenate([self.pose, self.twist], axis=1))
        return derived_signals(
            states, self.torques, self.stuck, self.params, self.vehicle, self.surface
        )

    @property
    def accel(self) -> np.ndarray:
        return self._derived["accel"]

    @property
    def wheel_rates(self) -> np.ndarray:
        return self._derived["wheel_rates"]

    @property
    def resistance(self) -> np.ndarray:
        return self._derived["resistance"]

    @property
    def contact_force(self) -> np.ndarray:
        return self._derived["contact_force"]

    @property
    def adhesion_use(self) -> np.ndarray:
        return self._derived["adhesion_use"]

    # ---- named signals ------------------------------------------------------------
    @property
    def X(self) -> np.ndarray:  # noqa: N802 - paper notation
        return self.pose[:, 0]

    @property
    def Y(self) -> np.ndarray:  # noqa: N802
        return self.pose[:, 1]

    @property
    def psi(self) -> np.ndarray:
        return self.pose[:, 2]

    @property
    def vx(self) -> np.ndarray:
        return self.twist[:, 0]

    @property
    def vy(self) -> np.ndarray:
        return self.twist[:, 1]

    @property
    def omega(self) -> np.ndarray:
        return self.twist[:, 2]

    @property
    def speed(self) -> np.ndarray:
        """Speed of the centre of mass, hypot(vx, vy) [m/s]."""
        return np.hypot(self.twist[:, 0], self.twist[:, 1])

    @property
    def slip(self) -> np.ndarray:
        """(n, 4) True where a wheel demands more than its adhesion (no-slip model invalid)."""
        return self.adhesion_use > 1.0

    @property
    def motor_power(self) -> np.ndarray:
        """Total motor power sum_i M_i phi_dot_i [W]."""
        return np.sum(self.torques * self.wheel_rates, axis=1)

    @property
    def resistance_power(self) -> np.ndarray:
        """Power lost to rolling resistance sum_i M_res_i phi_dot_i [W] (>= 0)."""
        return np.sum(self.resistance * self.wheel_rates, axis=1)

    def cumulative(self, signal: np.ndarray) -> np.ndarray:
        """Trapezoid integral of a sampled signal over time, same length (starts at 0)."""
        out = np.zeros_like(self.t)
        out[1:] = np.cumsum(0.5 * (signal[1:] + signal[:-1]) * np.diff(self.t))
        return out

    @property
    def kinetic_energy(self) -> np.ndarray:
        """Kinetic energy of body and wheels, 1/2 nu^T M nu with the exact inertia [J]."""
        mm = mass_matrix(self.vehicle)
        return 0.5 * np.einsum("ni,ij,nj->n", self.twist, mm, self.twist)

    # ---- notebook conveniences -----------------------------------------------------
    def plot(self, kind: str = "speeds", title: str | None = None):
        """A matplotlib Figure of this run: ``"speeds"`` (vx, vy, yaw rate vs time, as the
        paper's Fig. 5), ``"path"`` (X-Y plane) or ``"wheels"`` (rates, torques, resistance,
        adhesion use)."""
        from .plots import core

        makers = {"speeds": core.plot_speeds, "path": core.plot_path, "wheels": core.plot_wheels}
        if kind not in makers:
            raise UserInputError("kind", kind, f"one of {sorted(makers)}")
        return makers[kind](self, title)

    def __repr__(self) -> str:
        return (
            f"Trajectory(model={self.model!r}, method={self.method!r}, "
            f"{self.t.size} samples over {self.t[-1] - self.t[0]:g} s, "
            f"final pose X={self.X[-1]:.4g} m Y={self.Y[-1]:.4g} m psi={self.psi[-1]:.4g} rad, "
            f"speed {self.speed[-1]:.4g} m/s)"
        )

    # ---- tables and files -----------------------------------------------------------
    def to_dataframe(self) -> pd.DataFrame:
        """All signals as columns (SI units; names as in ``trajectory.csv``)."""
        cols: dict[str, np.ndarray] = {"t": self.t}
        for j, n in enumerate(("X", "Y", "psi")):
            cols[n] = self.pose[:, j]
        for j, n in enumerate(("vx", "vy", "omega")):
            cols[n] = self.twist[:, j]
        for i in range(4):
            cols[f"phi_dot_{i + 1}"] = self.wheel_rates[:, i]
        for i in range(4):
            cols[f"M_{i + 1}"] = self.torques[:, i]
        for j, n in enumerate(("ax", "ay", "alpha")):
            cols[n] = self.accel[:, j]
        for i in range(4):
            cols[f"M_res_{i + 1}"] = self.resistance[:, i]
        for i in range(4):
            cols[f"F_long_{i + 1}"] = self.contact_force[:, i, 0]
            cols[f"F_lat_{i + 1}"] = self.contact_force[:, i, 1]
        for i in range(4):
            cols[f"adhesion_use_{i + 1}"] = self.adhesion_use[:, i]
        cols["stuck"] = self.stuck.astype(int)
        return pd.DataFrame(cols)

    def to_csv(self, path: str | Path) -> Path:
        """Write :meth:`to_dataframe` as CSV, atomically."""
        return atomic_write_text(
            path, self.to_dataframe().to_csv(index=False, float_format="%.10g")
        )

    def to_parquet(self, path: str | Path) -> Path:
        """Write :meth:`to_dataframe` as Parquet (pyarrow), atomically."""
        import io

        buf = io.BytesIO()
        self.to_dataframe().to_parquet(buf, index=False)
        return atomic_write_bytes(path, buf.getvalue())

    def summary(self) -> dict[str, Any]:
        """Headline numbers: steady speed (if reached), time to 2/3 of it, distance, final
        pose, motor energy, energy lost to rolling resistance, kinetic energy, slip."""
        speed = self.speed
        t = self.t
        steady = steady_value(t, speed)
        reached = steady is not None and abs(speed[-1] - steady) <= 0.01 * steady
        t23 = time_to_fraction(t, speed, steady, 2.0 / 3.0) if steady is not None else None
        om_steady = steady_value(t, np.abs(self.omega))
        e_motor = float(self.cumulative(self.motor_power)[-1])
        e_res = float(self.cumulative(self.resistance_power)[-1])
        ke = self.kinetic_energy
        return {
            "model": self.model,
            "method": self.method,
            "duration_s": float(t[-1] - t[0]),
            "dt_s": self.dt_s,
            "steady_speed_m_s": steady,
            "steady_speed_reached": reached,
            "final_speed_m_s": float(speed[-1]),
            "time_to_two_thirds_steady_s": t23,
            "steady_yaw_rate_rad_s": om_steady,
            "max_speed_m_s": float(np.max(speed)),
            "distance_m": float(self.cumulative(speed)[-1]),
            "final_pose": {
                "X_m": float(self.X[-1]),
                "Y_m": float(self.Y[-1]),
                "psi_rad": float(self.psi[-1]),
            },
            "final_twist": {
                "vx_m_s": float(self.vx[-1]),
                "vy_m_s": float(self.vy[-1]),
                "omega_rad_s": float(self.omega[-1]),
            },
            "motor_energy_J": e_motor,
            "resistance_energy_J": e_res,
            "kinetic_energy_change_J": float(ke[-1] - ke[0]),
            "resistance_share_of_motor_energy": (e_res / e_motor) if e_motor > 0 else None,
            "max_adhesion_use": float(np.max(self.adhesion_use)),
            "slip_predicted": bool(np.any(self.slip)),
            "first_slip_time_s": (
                float(t[np.argmax(np.any(self.slip, axis=1))]) if np.any(self.slip) else None
            ),
            "stiction_band_m_s": self.stiction_band_m_s,
        }


def steady_value(t: np.ndarray, y: np.ndarray, window: float = 0.1, tol: float = 5e-3):
    """Steady value of a signal that settles exponentially, or None if it does not settle.

    Aitken's delta-squared extrapolation through three samples a ``window`` fraction of the
    run apart at its end, v* = (y1 y3 - y2^2) / (y1 + y3 - 2 y2): exact for
    y = v* - A exp(-t / tau), so the steady speed is found even when the run stops short of
    it (the paper's 25 s case reaches 99.7 %). Used when the tail is monotone and
    contracting; a tail that changes by less than ``tol`` (relative, our choice 0.5 %) is
    steady as it is. Otherwise None.
    """
    if t.size < 5 or not np.isfinite(y[-1]) or abs(y[-1]) <= 1e-9:
        return None
    span = t[-1] - t[0]
    idx = [int(np.searchsorted(t, t[-1] - k * window * span)) for k in (2, 1, 0)]
    y1, y2, y3 = (float(y[min(i, y.size - 1)]) for i in idx)
    d1, d2 = y2 - y1, y3 - y2
    if abs(d2) <= 1e-12 * abs(y3):
        return y3
    ratio = d2 / d1 if d1 != 0 else np.inf
    if 0.0 < ratio < 0.9:  # monotone, contracting tail: extrapolate
        return float(y3 + d2 * ratio / (1.0 - ratio))
    if abs(d2) <= tol * abs(y3) and abs(d1) <= tol * abs(y3):
        return y3
    return None


def time_to_fraction(t: np.ndarray, y: np.ndarray, target: float, fraction: float):
    """First time (linear interpolation) at which y reaches fraction * target, or None."""
    level = fraction * target
    idx = np.nonzero(y >= level)[0]
    if idx.size == 0:
        return None
    k = int(idx[0])
    if k == 0:
        return float(t[0])
    y0, y1 = y[k - 1], y[k]
    return float(t[k - 1] + (level - y0) / (y1 - y0) * (t[k] - t[k - 1]))


# ---------------------------------------------------------------------------------------
def validate_run(duration_s: float, dt_s: float, record_every: int) -> int:
    """Number of steps of a run; raises :class:`UserInputError` for an impossible one."""
    require_positive("duration_s", duration_s)
    require_positive("dt_s", dt_s)
    if dt_s > 0.05:
        raise UserInputError("dt_s", dt_s, "0 < dt_s <= 0.05 (RK4 accuracy; our bound)")
    n_steps = int(round(duration_s / dt_s))
    if n_steps < 1 or abs(n_steps * dt_s - duration_s) > 1e-9 * max(1.0, duration_s):
        raise UserInputError("duration_s", duration_s, f"a whole multiple of dt_s = {dt_s}")
    if record_every < 1 or n_steps % record_every:
        raise UserInputError("record_every", record_every, f"a divisor of the {n_steps} steps")
    return n_steps


def _initial_state(initial: np.ndarray | Sequence[float] | None, n: int) -> np.ndarray:
    if initial is None:
        return np.zeros((n, 6))
    s = np.asarray(initial, dtype=float)
    if s.shape == (6,):
        s = np.broadcast_to(s, (n, 6)).copy()
    if s.shape != (n, 6) or not np.all(np.isfinite(s)):
        raise UserInputError(
            "initial", s.tolist(), f"six finite numbers (X, Y, psi, vx, vy, omega) x {n}"
        )
    return s


def _loaded(vehicle: Vehicle, slope_angle_rad: float) -> tuple[Vehicle, np.ndarray | None]:
    """The vehicle with its normal loads on the slope, and the gravity force along it."""
    if not slope_angle_rad:
        return vehicle, None
    loaded = vehicle.with_loads(vehicle.loads_N * math.cos(slope_angle_rad))
    return loaded, slope_force(vehicle, slope_angle_rad)


@functools.lru_cache(maxsize=4096)
def _vehicle_model(
    vehicle: Vehicle, model: str, slope_angle_rad: float, options: tuple
) -> tuple[ModelForm, FormFacts]:
    """Model form and its facts for one vehicle, computed once per distinct vehicle (a sweep
    over floors or torques reuses them; vehicles and options are immutable values)."""
    veh, f_ext = _loaded(vehicle, slope_angle_rad)
    form = model_form(model, veh, f_ext, **dict(options))
    return form, form_facts(form, veh)


def prepare(
    vehicle: Vehicle,
    surface: Surface,
    model: str,
    dt_s: float,
    slope_angle_rad: float = 0.0,
    **model_options: Any,
) -> tuple[ModelForm, np.ndarray, Vehicle]:
    """Model form and kernel parameter row of one vehicle on one surface.

    On a slope (falling along +x) the normal loads are P cos(alpha) and gravity adds
    m g sin(alpha) along x. Returns (form, params, vehicle with the loads used).
    """
    slope = float(slope_angle_rad)
    form, facts = _vehicle_model(vehicle, model, slope, tuple(sorted(model_options.items())))
    veh, _ = _loaded(vehicle, slope)
    eps = stiction_band(form, veh, surface, dt_s, facts)
    return form, pack(form, veh, surface, eps, facts), veh


def derived_signals(
    states: np.ndarray,
    torques: np.ndarray,
    stuck: np.ndarray,
    params: np.ndarray,
    vehicle: Vehicle,
    surface: Surface,
) -> dict[str, np.ndarray]:
    """Wheel rates, resistance, accelerations, contact forces and adhesion use along a
    recorded run of one vehicle (states (n, 6), torques (n, 4), stuck (n,))."""
    n = states.shape[0]
    torques = np.ascontiguousarray(torques, dtype=float)
    rates = np.empty((n, 4))
    mres = np.empty((n, 4))
    accel = np.empty((n, 3))
    K.outputs(states, torques, params, rates, mres, accel)
    if np.any(stuck):
        # Held at rest: static resistance balances the torques, the body does not accelerate.
        rates[stuck] = 0.0
        accel[stuck] = 0.0
        mres[stuck] = torques[stuck] + params[K.Q0 : K.Q0 + 4]
    jw = params[K.JW0 : K.JW0 + 12].reshape(4, 3)
    wheel_acc = accel @ jw.T
    j1 = vehicle.spin_inertias_kgm2
    cos_d = params[K.CD0 : K.CD0 + 4]
    # Force along the roller axis that wheel i needs (massless rollers: the floor pushes
    # along gamma_i only): lambda = (M - M_res - J1 phi_ddot) / (R cos delta).
    lam = (torques - mres - j1 * wheel_acc) / (vehicle.radii_m * cos_d)
    f_long = lam * cos_d
    f_lat = lam * params[K.SD0 : K.SD0 + 4]
    normal = vehicle.loads_N
    use = np.hypot(
        f_long / (surface.adhesion_longitudinal * normal),
        f_lat / (surface.adhesion_lateral * normal),
    )
    return {
        "accel": accel,
        "wheel_rates": rates,
        "resistance": mres,
        "contact_force": np.stack([f_long, f_lat], axis=-1),
        "adhesion_use": use,
    }


def build_trajectory(
    t: np.ndarray,
    states: np.ndarray,
    torques: np.ndarray,
    stuck: np.ndarray,
    params: np.ndarray,
    vehicle: Vehicle,
    surface: Surface,
    model: str,
    dt_s: float,
    method: str,
    meta: dict[str, Any] | None = None,
) -> Trajectory:
    """A :class:`Trajectory` from recorded states (n, 6), torques (n, 4) and stuck flags,
    for integrators written elsewhere (e.g. a compiled closed loop) on a kernel parameter
    row from :func:`prepare`. Derived signals are computed on first use."""
    return Trajectory(
        t=np.asarray(t, dtype=float),
        pose=np.ascontiguousarray(states[:, :3]),
        twist=np.ascontiguousarray(states[:, 3:]),
        torques=np.ascontiguousarray(torques, dtype=float),
        stuck=np.asarray(stuck, dtype=bool),
        params=params,
        model=model,
        vehicle=vehicle,
        surface=surface,
        dt_s=dt_s,
        method=method,
        meta=dict(meta or {}),
    )


def simulate(
    vehicle: Vehicle,
    surface: Surface,
    drive: Any,
    duration_s: float,
    dt_s: float = 1e-3,
    *,
    model: str = "exact",
    initial: np.ndarray | Sequence[float] | None = None,
    method: str = "rk4",
    control_period_s: float | None = None,
    record_every: int = 1,
    slope_angle_rad: float = 0.0,
    rtol: float = 1e-11,
    atol: float = 1e-12,
    **model_options: Any,
) -> Trajectory:
    """Simulate one vehicle from ``initial`` (default: at rest at the origin).

    Args:
        vehicle, surface: parameters.
        drive: four torques [N m], a :class:`TorqueSchedule`, or a callable
            ``(t, state) -> torques`` held over each control period (default: dt_s).
        duration_s, dt_s: run length and step [s]; duration must be a multiple of dt.
        model: "exact" (default) or "paper" (eqs. 27-28 as printed; option
            ``resistance="pattern"|"literal"``).
        initial: (X, Y, psi, vx, vy, omega) in SI units.
        method: "rk4" (compiled fixed step) or "reference" (solve_ivp DOP853 at
            rtol/atol, sampled at the same times; slow, for verification).
        record_every: keep every k-th step.
        slope_angle_rad: ground slope falling along the body's +x axis (coast-down tests).

    Returns: a :class:`Trajectory`.
    """
    if method not in METHODS:
        raise UserInputError("method", method, f"one of {METHODS}")
    n_steps = validate_run(duration_s, dt_s, record_every)
    drive = as_drive(drive)
    form, params, veh = prepare(vehicle, surface, model, dt_s, slope_angle_rad, **model_options)
    s0 = _initial_state(initial, 1)
    t = np.arange(n_steps // record_every + 1) * dt_s * record_every
    meta = {"slope_angle_rad": slope_angle_rad, **model_options}
    if isinstance(drive, TorqueSchedule):
        if drive.batch_size != 1:
            raise UserInputError(
                "drive", f"batch of {drive.batch_size}", "one schedule for one vehicle"
            )
        torques = drive.at(t)[0]
        if method == "rk4":
            states, stuck = K.run_batch(
                s0, 0.0, dt_s, n_steps, record_every, drive.times_s, drive.torques_Nm, params[None]
            )
            states = states[:, 0]
            stuck = np.concatenate([[K.is_stuck(s0[0], torques[0], params)], stuck[:, 0]])
        else:
            states, stuck = _reference(s0[0], t, drive, params, rtol, atol)
    else:
        period = dt_s if control_period_s is None else control_period_s
        states, stuck, torques = _closed_loop(
            drive, s0, params[None], dt_s, n_steps, record_every, period, method, rtol, atol
        )
        states, stuck, torques = states[:, 0], stuck[:, 0], torques[:, 0]
    return build_trajectory(
        t, states, torques, stuck, params, veh, surface, model, dt_s, method, meta
    )


def _closed_loop(
    controller: Controller,
    s0: np.ndarray,
    params: np.ndarray,
    dt_s: float,
    n_steps: int,
    record_every: int,
    period_s: float,
    method: str,
    rtol: float,
    atol: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Zero-order-hold loop: the controller is called at the start of every period."""
    n_sub = int(round(period_s / dt_s))
    if n_sub < 1 or abs(n_sub * dt_s - period_s) > 1e-9:
        raise UserInputError("control_period_s", period_s, f"a whole multiple of dt_s = {dt_s}")
    n = s0.shape[0]
    n_rec = n_steps // record_every + 1
    states = np.empty((n_rec, n, 6))
    stuck = np.zeros((n_rec, n), dtype=bool)
    torques = np.empty((n_rec, n, 4))
    states[0] = s0
    s = s0.copy()
    step = 0
    zero_t = np.zeros(1)
    while step < n_steps:
        t_now = step * dt_s
        m = np.asarray(controller(t_now, s if n > 1 else s[0]), dtype=float)
        m = np.broadcast_to(m, (n, 4)) if m.shape in ((4,), (n, 4)) else None
        if m is None or not np.all(np.isfinite(m)):
            raise UserInputError(
                "controller output", "bad", f"finite torques of shape (4,) or ({n}, 4)"
            )
        steps = min(n_sub, n_steps - step)
        if method == "rk4":
            seg, seg_stuck = K.run_batch(
                s, t_now, dt_s, steps, 1, zero_t, m[:, None, :].copy(), params
            )
        else:
            seg = np.empty((steps + 1, n, 6))
            seg_stuck = np.zeros((steps, n), dtype=bool)
            tt = t_now + np.arange(steps + 1) * dt_s
            for k in range(n):
                sched = TorqueSchedule.constant(m[k])
                st, sk = _reference(s[k], tt, sched, params[k], rtol, atol)
                seg[:, k], seg_stuck[:, k] = st, sk[1:]
        for j in range(1, steps + 1):
            g = step + j
            if g % record_every == 0:
                r = g // record_every
                states[r] = seg[j]
                stuck[r] = seg_stuck[j - 1]
                torques[r] = m
        if step == 0:
            torques[0] = m
        s = seg[-1].copy()
        step += steps
    return states, stuck, torques


def _reference(
    s0: np.ndarray,
    t_eval: np.ndarray,
    schedule: TorqueSchedule,
    params: np.ndarray,
    rtol: float,
    atol: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Adaptive DOP853 reference with the same hybrid stiction logic as the kernel.

    Integrates between schedule knots (so kinks in the input fall on segment ends); stops
    at the event "every wheel centre slower than v_eps" and holds the vehicle at rest while
    the static resistance can balance the torques.
    """
    from scipy.integrate import solve_ivp

    knots = schedule.times_s
    m_knots = schedule.torques_Nm
    eps = params[K.IEPS]
    x0 = params[K.X0 : K.X0 + 4]
    y0 = params[K.Y0 : K.Y0 + 4]

    seg_end = [np.inf]  # end of the current segment: torques there are its left limit

    def torque(t: float) -> np.ndarray:
        m = np.empty(4)
        K.torque_at_side(t, knots, m_knots, 0, t >= seg_end[0], m)
        return m

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        ds = np.empty(6)
        K.deriv(y, torque(t), params, ds)
        return ds

    def entering_rest(t: float, y: np.ndarray) -> float:
        ux = y[3] - y[5] * y0
        uy = y[4] + y[5] * x0
        return float(np.max(np.hypot(ux, uy)) - eps * (1 - 1e-9))

    entering_rest.terminal = True  # type: ignore[attr-defined]
    entering_rest.direction = -1  # type: ignore[attr-defined]

    t_end = float(t_eval[-1])
    bounds = sorted({float(t_eval[0]), t_end, *[float(k) for k in knots if t_eval[0] < k < t_end]})
    out = np.empty((t_eval.size, 6))
    stuck = np.zeros(t_eval.size, dtype=bool)
    y = np.asarray(s0, dtype=float).copy()
    hops = 0
    for a, b in zip(bounds[:-1], bounds[1:]):
        t = a
        seg_end[0] = b
        while t < b - 1e-15:
            mask = (t_eval >= t) & (t_eval <= b)
            if K.is_stuck(y, torque(t), params):
                y[3:] = 0.0
                out[mask] = y
                stuck[mask] = True
                break
            sol = solve_ivp(
                rhs,
                (t, b),
                y,
                method="DOP853",
                rtol=rtol,
                atol=atol,
                dense_output=True,
                events=entering_rest,
            )
            t_stop = float(sol.t[-1])
            sel = mask & (t_eval <= t_stop)
            if np.any(sel):
                out[sel] = sol.sol(t_eval[sel]).T
            y = sol.y[:, -1].copy()
            if sol.status == 1:  # entered the stiction band
                if K.is_stuck(y, torque(t_stop), params):
                    y[3:] = 0.0
                    rest = mask & (t_eval > t_stop)
                    out[rest] = y
                    stuck[rest] = True
                    break
                # not held: step over the event by a hair and go on
                hops += 1
                if hops > MAX_EVENT_HOPS:
                    raise RuntimeError(
                        f"reference integrator stalled at t = {t_stop:.6g} s at the edge of "
                        f"the stiction band ({hops} event hops)"
                    )
                t = t_stop
                sol2 = solve_ivp(
                    rhs, (t, min(b, t + 1e-9)), y, method="DOP853", rtol=rtol, atol=atol
                )
                y = sol2.y[:, -1].copy()
                t = float(sol2.t[-1])
                continue
            t = b
    return out, stuck


# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BatchTrajectory:
    """Result of :func:`simulate_batch`: arrays with shape (N, n, ...) (vehicle axis first)."""

    trajectories: tuple[Trajectory, ...]

    def __len__(self) -> int:
        return len(self.trajectories)

    def __getitem__(self, i: int) -> Trajectory:
        return self.trajectories[i]

    @property
    def t(self) -> np.ndarray:
        return self.trajectories[0].t

    def stack(self, name: str) -> np.ndarray:
        """A signal of every vehicle stacked: e.g. ``stack("twist")`` -> (N, n, 3)."""
        return np.stack([getattr(tr, name) for tr in self.trajectories])


def simulate_batch(
    vehicles: Sequence[Vehicle],
    surfaces: Sequence[Surface] | Surface,
    drive: Any,
    duration_s: float,
    dt_s: float = 1e-3,
    *,
    model: str | Sequence[str] = "exact",
    initial: np.ndarray | None = None,
    control_period_s: float | None = None,
    record_every: int = 1,
    postprocess: bool = True,
    **model_options: Any,
) -> BatchTrajectory | tuple[np.ndarray, np.ndarray]:
    """Simulate N vehicles in one compiled call (RK4).

    ``surfaces`` and ``model`` take one value or N; ``drive`` is (4,) or (N, 4) torques, a
    schedule (shared or per vehicle), or a callable ``f(t, states (N, 6)) -> (N, 4)``.
    With ``postprocess=False`` returns the raw (t, states (n, N, 6)) for speed.
    """
    n = len(vehicles)
    if n == 0:
        raise UserInputError("vehicles", 0, "at least one vehicle")
    surfs = [surfaces] * n if isinstance(surfaces, Surface) else list(surfaces)
    models = [model] * n if isinstance(model, str) else list(model)
    if len(surfs) != n or len(models) != n:
        raise UserInputError("surfaces/model", (len(surfs), len(models)), f"one or {n} values")
    n_steps = validate_run(duration_s, dt_s, record_every)
    prepared = [prepare(v, s, m, dt_s, **model_options) for v, s, m in zip(vehicles, surfs, models)]
    params = np.stack([p for _, p, _ in prepared])
    s0 = _initial_state(initial, n)
    t = np.arange(n_steps // record_every + 1) * dt_s * record_every
    drive = as_drive(drive)
    if isinstance(drive, TorqueSchedule):
        if drive.batch_size not in (1, n):
            raise UserInputError("drive", f"batch of {drive.batch_size}", f"1 or {n} schedules")
        states, stuck_steps = K.run_batch(
            s0, 0.0, dt_s, n_steps, record_every, drive.times_s, drive.torques_Nm, params
        )
        if not postprocess:
            return t, states
        m_all = drive.at(t)
        m_all = np.broadcast_to(m_all, (n, t.size, 4))
        stuck0 = np.array([K.is_stuck(s0[k], m_all[k, 0], params[k]) for k in range(n)])
        stuck = np.concatenate([stuck0[None], stuck_steps], axis=0)
    else:
        period = dt_s if control_period_s is None else control_period_s
        states, stuck, m_rec = _closed_loop(
            drive, s0, params, dt_s, n_steps, record_every, period, "rk4", 0.0, 0.0
        )
        if not postprocess:
            return t, states
        m_all = np.moveaxis(m_rec, 1, 0)
    trajs = tuple(
        build_trajectory(
            t,
            states[:, k],
            m_all[k],
            stuck[:, k],
            params[k],
            prepared[k][2],
            surfs[k],
            models[k],
            dt_s,
            "rk4",
            dict(model_options),
        )
        for k in range(n)
    )
    return BatchTrajectory(trajs)
