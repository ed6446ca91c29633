"""Simulation entry points.

* :func:`simulate` - one vehicle; fixed-step RK4 (compiled) or an adaptive high-accuracy
  reference (scipy ``solve_ivp``, DOP853) that the tests use to check the RK4 kernel.
* :func:`simulate_batch` - N vehicles (different parameters, surfaces, torques, models) in
  one call to the same compiled kernels: a sweep and a Monte Carlo study are the same code
  as one run.

Both work for every model of :data:`mecanum.dynamics.MODELS`; the results are a
:class:`~mecanum.trajectory.Trajectory` and a :class:`~mecanum.trajectory.BatchTrajectory`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .drive import Controller, TorqueSchedule, as_drive
from .dynamics.integrate import sample_times
from .dynamics.registry import Prepared, get_model
from .errors import UserInputError, require_positive
from .limits import batch_bytes_per_row, check_api_memory, trajectory_bytes_per_row
from .surface import Surface, surface_preset
from .trajectory import (
    BASE_COLUMNS,
    BatchTrajectory,
    Trajectory,
    steady_value,
    time_to_fraction,
    with_states,
)
from .validity import warn_validity
from .vehicle import Vehicle, vehicle_preset

METHODS = ("rk4", "reference")

__all__ = [
    "BASE_COLUMNS",
    "METHODS",
    "BatchTrajectory",
    "Trajectory",
    "build_trajectory",
    "prepare",
    "prepare_model",
    "simulate",
    "simulate_batch",
    "steady_value",
    "time_to_fraction",
    "validate_run",
]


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


def _check_memory(rows: int, per_row: int, duration_s: float) -> None:
    """Refuse a run whose recorded samples would exceed the memory limit (the same guard
    as the command line's, :mod:`mecanum.limits`)."""
    check_api_memory(rows * per_row, rows, "duration_s", duration_s)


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


def _model_state(spec, vehicle: Vehicle, s6: np.ndarray) -> np.ndarray:
    """Initial states (N, 6) as the model's full states (N, n_state)."""
    if spec.initial_state is None:
        return s6
    return np.stack([spec.initial_state(vehicle, s) for s in s6])


def prepare_model(
    vehicle: Vehicle,
    surface: Surface,
    model: str,
    dt_s: float,
    slope_angle_rad: float = 0.0,
    **model_options: Any,
) -> Prepared:
    """One vehicle on one surface made ready for a registered model (its parameter row).

    On a slope (falling along +x) the normal loads are P cos(alpha) and gravity adds
    m g sin(alpha) along x.
    """
    spec = get_model(model)
    return spec.prepare(vehicle, surface, dt_s, slope_angle_rad, **model_options)


def prepare(
    vehicle: Vehicle,
    surface: Surface,
    model: str,
    dt_s: float,
    slope_angle_rad: float = 0.0,
    **model_options: Any,
) -> tuple[Any, np.ndarray, Vehicle]:
    """As :func:`prepare_model`, as the tuple (form, raw parameter row, vehicle with the
    loads used) that compiled closed loops take."""
    p = prepare_model(vehicle, surface, model, dt_s, slope_angle_rad, **model_options)
    return p.form, p.params.row, p.vehicle


def build_trajectory(
    t: np.ndarray,
    states: np.ndarray,
    torques: np.ndarray,
    stuck: np.ndarray,
    params: Any,
    vehicle: Vehicle,
    surface: Surface,
    model: str,
    dt_s: float,
    method: str,
    meta: dict[str, Any] | None = None,
    *,
    owned: bool = False,
) -> Trajectory:
    """A :class:`Trajectory` from recorded states (n, n_state), torques (n, 4) and stuck
    flags, for integrators written elsewhere (e.g. a compiled closed loop) on a parameter
    row from :func:`prepare` (raw or named). Derived signals are computed on first use.

    ``owned``: ``states`` is the caller's fresh float64 C-contiguous array that nothing
    changes afterwards (an integrator's own result): the trajectory keeps it as its full
    state (:func:`~mecanum.trajectory.with_states`) and its pose, twist and extra states
    are views of it, not copies (for a long run the copies and their page faults cost a
    quarter of integrating it). Otherwise they are copies, and the caller may reuse
    ``states``."""
    if owned:
        states = np.ascontiguousarray(states, dtype=float)  # no copy: an integrator's own
        split = (states[:, :3], states[:, 3:6], states[:, 6:])
    else:
        split = (
            np.ascontiguousarray(states[:, :3]),
            np.ascontiguousarray(states[:, 3:6]),
            np.ascontiguousarray(states[:, 6:]),
        )
    traj = Trajectory(
        t=np.asarray(t, dtype=float),
        pose=split[0],
        twist=split[1],
        extra_states=split[2] if states.shape[1] > 6 else None,
        torques=np.ascontiguousarray(torques, dtype=float),
        stuck=np.asarray(stuck, dtype=bool),
        params=get_model(model).wrap(params),
        model=model,
        vehicle=vehicle,
        surface=surface,
        dt_s=dt_s,
        method=method,
        meta=dict(meta or {}),
    )
    return with_states(traj, states) if owned else traj


def simulate(
    vehicle: Vehicle | str,
    surface: Surface | str,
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
    check_validity: bool = True,
    **model_options: Any,
) -> Trajectory:
    """Simulate one vehicle from ``initial`` (default: at rest at the origin).

    Args:
        vehicle, surface: parameters, or preset names (``"paper-table-1"``, ``"concrete"``).
        drive: four torques [N m], a :class:`TorqueSchedule`, or a callable
            ``(t, state) -> torques`` held over each control period (default: dt_s).
        duration_s, dt_s: run length and step [s]; duration must be a multiple of dt.
        model: a name of :data:`mecanum.dynamics.MODELS`: "exact" (default) or "paper"
            (eqs. 27-28 as printed; option ``resistance="pattern"|"literal"``).
        initial: (X, Y, psi, vx, vy, omega) in SI units.
        method: "rk4" (compiled fixed step) or "reference" (solve_ivp DOP853 at
            rtol/atol, sampled at the same times; slow, for verification).
        record_every: keep every k-th step.
        slope_angle_rad: ground slope falling along the body's +x axis (coast-down tests).
        check_validity: warn (:mod:`mecanum.validity`) if a no-slip run exceeds adhesion
            use 1 (invalid from then on; ``model="slip"`` is the model for it) or the
            vehicle stalls (held at rest under applied torques).

    Returns: a :class:`Trajectory`.
    """
    if method not in METHODS:
        raise UserInputError("method", method, f"one of {METHODS}")
    if isinstance(vehicle, str):
        vehicle = vehicle_preset(vehicle)
    if isinstance(surface, str):
        surface = surface_preset(surface)
    spec = get_model(model)
    n_steps = validate_run(duration_s, dt_s, record_every)
    _check_memory(n_steps // record_every + 1, trajectory_bytes_per_row(spec.state_dim), duration_s)
    drive = as_drive(drive)
    prep = spec.prepare(vehicle, surface, dt_s, slope_angle_rad, **model_options)
    params = prep.params.row
    s0 = _model_state(spec, prep.vehicle, _initial_state(initial, 1))
    t = sample_times(n_steps, dt_s, record_every)
    meta = {"slope_angle_rad": slope_angle_rad, **model_options}
    if isinstance(drive, TorqueSchedule):
        if drive.batch_size != 1:
            raise UserInputError(
                "drive", f"batch of {drive.batch_size}", "one schedule for one vehicle"
            )
        if method == "rk4":
            states, stuck = spec.run_batch(
                s0, 0.0, dt_s, n_steps, record_every, drive.times_s, drive.torques_Nm, params[None]
            )
            states = states[:, 0]
            torques = drive.at(t)[0]
            held = np.empty(t.size, dtype=bool)  # the initial state's flag, then the steps'
            held[0] = spec.initially_stuck(s0[0], torques[0], params)
            held[1:] = stuck[:, 0]
            stuck = held
        else:
            torques = drive.at(t)[0]
            states, stuck = spec.reference(s0[0], t, drive, params, rtol, atol)
    else:
        period = dt_s if control_period_s is None else control_period_s
        states, stuck, torques = _closed_loop(
            spec, drive, s0, params[None], dt_s, n_steps, record_every, period, method, rtol, atol
        )
        states, stuck, torques = states[:, 0], stuck[:, 0], torques[:, 0]
    traj = build_trajectory(
        t, states, torques, stuck, prep.params, prep.vehicle, surface, model, dt_s, method, meta,
        owned=True,  # this call's own integrator output, C-contiguous (one vehicle of N = 1)
    )  # fmt: skip
    if check_validity:
        warn_validity(traj.validity(adhesion=False))
    return traj


def _closed_loop(
    spec,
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
    """Zero-order-hold loop of vehicles of one model: the controller is called at the start
    of every period."""
    n_sub = int(round(period_s / dt_s))
    if n_sub < 1 or abs(n_sub * dt_s - period_s) > 1e-9:
        raise UserInputError("control_period_s", period_s, f"a whole multiple of dt_s = {dt_s}")
    n = s0.shape[0]
    n_rec = n_steps // record_every + 1
    states = np.empty((n_rec, n, s0.shape[1]))
    stuck = np.zeros((n_rec, n), dtype=bool)
    torques = np.empty((n_rec, n, 4))
    states[0] = s0
    s = s0.copy()
    step = 0
    zero_t = np.zeros(1)
    while step < n_steps:
        t_now = step * dt_s
        pose_twist = s[:, :6]  # what a controller sees, whatever the model's state
        m = np.asarray(controller(t_now, pose_twist if n > 1 else pose_twist[0]), dtype=float)
        m = np.broadcast_to(m, (n, 4)) if m.shape in ((4,), (n, 4)) else None
        if m is None or not np.all(np.isfinite(m)):
            raise UserInputError(
                "controller output", "bad", f"finite torques of shape (4,) or ({n}, 4)"
            )
        steps = min(n_sub, n_steps - step)
        if method == "rk4":
            seg, seg_stuck = spec.run_batch(
                s, t_now, dt_s, steps, 1, zero_t, m[:, None, :].copy(), params
            )
        else:
            seg = np.empty((steps + 1, n, s0.shape[1]))
            seg_stuck = np.zeros((steps, n), dtype=bool)
            tt = t_now + np.arange(steps + 1) * dt_s
            for k in range(n):
                sched = TorqueSchedule.constant(m[k])
                st, sk = spec.reference(s[k], tt, sched, params[k], rtol, atol)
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


# ---------------------------------------------------------------------------------------
def simulate_batch(
    vehicles: Sequence[Vehicle | str],
    surfaces: Sequence[Surface | str] | Surface | str,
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
) -> BatchTrajectory:
    """Simulate N vehicles in one compiled call per model (RK4).

    ``surfaces`` and ``model`` take one value or N; ``drive`` is (4,) or (N, 4) torques, a
    schedule (shared or per vehicle), or a callable ``f(t, states (N, 6)) -> (N, 4)``
    (one model for all vehicles then). Returns a :class:`BatchTrajectory`: ``.t`` and the
    raw ``.states`` (n, N, 6) at once, per-vehicle trajectories built on first use.
    ``postprocess`` is accepted for compatibility and changes nothing (the per-vehicle
    results are lazy).
    """
    del postprocess
    vehicles = [vehicle_preset(v) if isinstance(v, str) else v for v in vehicles]
    if isinstance(surfaces, str):
        surfaces = surface_preset(surfaces)
    elif not isinstance(surfaces, Surface):
        surfaces = [surface_preset(f) if isinstance(f, str) else f for f in surfaces]
    n = len(vehicles)
    if n == 0:
        raise UserInputError("vehicles", 0, "at least one vehicle")
    surfs = [surfaces] * n if isinstance(surfaces, Surface) else list(surfaces)
    models = [model] * n if isinstance(model, str) else list(model)
    if len(surfs) != n or len(models) != n:
        raise UserInputError("surfaces/model", (len(surfs), len(models)), f"one or {n} values")
    specs = {m: get_model(m) for m in models}
    n_steps = validate_run(duration_s, dt_s, record_every)
    per_row = batch_bytes_per_row(
        max(sp.state_dim for sp in specs.values()),
        closed_loop=callable(drive) and not isinstance(drive, TorqueSchedule),
    )
    _check_memory((n_steps // record_every + 1) * n, per_row, duration_s)
    s0 = _initial_state(initial, n)
    t = sample_times(n_steps, dt_s, record_every)
    n_rec = t.size
    drive = as_drive(drive)
    model_arr = np.array(models, dtype=object)
    groups: dict[str, np.ndarray] = {m: np.flatnonzero(model_arr == m) for m in specs}
    # the vehicles made ready per model: rows (vectorised where the model allows) and the
    # vehicles with the loads used; per-vehicle Prepared objects only on demand
    rows_of: dict[str, np.ndarray] = {}
    loaded: list[Vehicle | None] = [None] * n
    for m, idx in groups.items():
        spec = specs[m]
        if spec.prepare_batch is not None:
            rows, vehs = spec.prepare_batch(
                [vehicles[k] for k in idx], [surfs[k] for k in idx], dt_s, 0.0, **model_options
            )
        else:
            preps = [spec.prepare(vehicles[k], surfs[k], dt_s, 0.0, **model_options) for k in idx]
            rows = np.stack([p.params.row for p in preps])
            vehs = [p.vehicle for p in preps]
        rows_of[m] = rows
        for j, k in enumerate(idx):
            loaded[k] = vehs[j]
    pos_in_group = np.empty(n, dtype=np.int64)
    for idx in groups.values():
        pos_in_group[idx] = np.arange(idx.size)

    def row_of(k: int) -> np.ndarray:
        return rows_of[models[k]][pos_in_group[k]]

    def init_of(m: str, idx: np.ndarray) -> np.ndarray:
        spec = specs[m]
        if spec.initial_state is None:
            return s0[idx]
        return np.stack([spec.initial_state(loaded[k], s0[k]) for k in idx])

    # one model: the kernel's own arrays are the result (no copy); several: gathered here
    several = len(groups) > 1
    states = np.empty((n_rec, n, 6)) if several else np.empty((0, n, 6))
    extra: dict[int, np.ndarray] = {}
    stuck_steps = np.zeros((n_rec - 1, n) if several else (0, n), dtype=bool)
    m_rec: np.ndarray | None = None
    if isinstance(drive, TorqueSchedule):
        if drive.batch_size not in (1, n):
            raise UserInputError("drive", f"batch of {drive.batch_size}", f"1 or {n} schedules")
        for m, idx in groups.items():
            knot_m = drive.torques_Nm if drive.batch_size == 1 else drive.torques_Nm[idx]
            st, sk = specs[m].run_batch(
                init_of(m, idx), 0.0, dt_s, n_steps, record_every, drive.times_s, knot_m,
                rows_of[m],
            )  # fmt: skip
            if len(groups) == 1:
                states, stuck_steps = st, sk
            else:
                states[:, idx] = st[:, :, :6]
                stuck_steps[:, idx] = sk
            if st.shape[2] > 6:
                for j, k in enumerate(idx):
                    extra[int(k)] = st[:, j, 6:]
    else:
        if len(specs) > 1:
            raise UserInputError("model", sorted(specs), "one model for a closed-loop batch")
        spec = specs[models[0]]
        period = dt_s if control_period_s is None else control_period_s
        states, stuck, m_rec = _closed_loop(
            spec, drive, init_of(models[0], groups[models[0]]), rows_of[models[0]], dt_s,
            n_steps, record_every, period, "rk4", 0.0, 0.0,
        )  # fmt: skip
        stuck_steps = stuck[1:]
    full_states = states

    def torques_of(k: int) -> np.ndarray:
        if m_rec is not None:
            return m_rec[:, k]
        sched = drive if drive.batch_size == 1 else None  # type: ignore[union-attr]
        if sched is None:
            sched = TorqueSchedule(drive.times_s, drive.torques_Nm[k])  # type: ignore[union-attr]
        return sched.at(t)[0]

    def build(k: int) -> Trajectory:
        m_k = torques_of(k)
        spec = specs[models[k]]
        row = row_of(k)
        st_k = (
            full_states[:, k]
            if k not in extra
            else np.concatenate([full_states[:, k, :6], extra[k]], axis=1)
        )
        if m_rec is None:
            stuck0 = spec.initially_stuck(st_k[0], m_k[0], row)
        else:
            stuck0 = False
        stuck_k = np.concatenate([[stuck0], stuck_steps[:, k]])
        return build_trajectory(
            t,
            st_k,
            m_k,
            stuck_k,
            row,
            loaded[k],
            surfs[k],
            models[k],
            dt_s,
            "rk4",
            dict(model_options),
        )

    return BatchTrajectory(t=t, states=states, build=build)
