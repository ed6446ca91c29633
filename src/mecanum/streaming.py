"""Long runs streamed to disk: one vehicle integrated in chunks of time, each chunk written
to the output files as soon as it is computed, so that memory stays bounded whatever the
run's length (issue 8 D8).

Each chunk starts from the previous chunk's final state (the whole state of the model,
e.g. the wheel spin rates of ``slip``; the stick-slip law of the no-slip models keeps no
state besides it) through the model's ordinary ``run_batch`` entry point with the chunk's
start time. The written table is the one :meth:`Trajectory.to_columns` gives for the whole
run: the same states bit for bit for a constant torque or a step schedule, and to rounding
where a ramp is interpolated (the kernel evaluates the schedule at ``t0 + n dt`` with the
chunk's ``t0``, which differs from ``n dt`` of an unchunked run in the last bit).

The summary is accumulated along the way (running maxima, energies as the same sequential
trapezoid sums, the samples the steady-value extrapolation reads, stick and release events
with the two samples before each chunk as context); the one quantity that needs the whole
speed signal after the run (the time to two thirds of the steady speed) is read back from a
scratch file of the speeds (8 bytes a sample, on disk).
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import limits
from .drive import TorqueSchedule, as_drive
from .dynamics.registry import get_model
from .errors import UserInputError
from .surface import Surface, surface_preset
from .tablefile import TableWriter
from .trajectory import (
    Trajectory,
    steady_from_samples,
    steady_sample_times,
    stick_slip_transitions,
)
from .vehicle import Vehicle, vehicle_preset

#: Samples of context kept from one chunk for the next (stick-slip interpolation reads the
#: two samples before a transition).
OVERLAP = 2


@dataclass(frozen=True)
class StreamedRun:
    """What :func:`simulate_to_file` returns instead of a :class:`Trajectory`: the run's
    summary (the same keys as :meth:`Trajectory.summary`), where the table went and how
    many samples and chunks it has, and the model's final state."""

    summary: dict[str, Any]
    rows: int
    chunks: int
    final_state: np.ndarray
    csv_path: Path | None = None
    parquet_path: Path | None = None

    def __repr__(self) -> str:
        files = ", ".join(str(p) for p in (self.csv_path, self.parquet_path) if p is not None)
        return (
            f"StreamedRun(model={self.summary.get('model')!r}, {self.rows:,} samples in "
            f"{self.chunks} chunks -> {files or 'no file'}, "
            f"distance {self.summary.get('distance_m', float('nan')):.4g} m)"
        )


def simulate_to_file(
    vehicle: Vehicle | str,
    surface: Surface | str,
    drive: Any,
    duration_s: float,
    dt_s: float = 1e-3,
    *,
    csv: str | os.PathLike[str] | None = None,
    parquet: str | os.PathLike[str] | None = None,
    model: str = "exact",
    initial: Any = None,
    record_every: int = 1,
    slope_angle_rad: float = 0.0,
    chunk_rows: int | None = None,
    check_validity: bool = True,
    **model_options: Any,
) -> StreamedRun:
    """As :func:`mecanum.simulate` (fixed-step RK4, a torque schedule), but the trajectory
    table (the columns of ``trajectory.csv``) is written to ``csv`` and/or ``parquet`` as
    it is computed, in chunks of ``chunk_rows`` recorded samples (default: from the memory
    limit, :func:`mecanum.limits.stream_chunk_rows`). Each file appears complete or not at
    all (written beside, renamed at the end). Returns a :class:`StreamedRun`.
    """
    if csv is None and parquet is None:
        raise UserInputError("csv/parquet", None, "at least one output file")
    paths = [Path(p) for p in (csv, parquet) if p is not None]
    parts = [p.with_name(f".{p.name}.{os.getpid()}.partial") for p in paths]
    rows_est = limits.recorded_rows(duration_s, dt_s, max(1, int(record_every)))
    limits.check_disk_space(rows_est, paths[0].parent, "duration_s", duration_s)
    part_of = dict(zip(paths, parts))
    try:
        with TableWriter(
            part_of.get(Path(csv)) if csv is not None else None,
            part_of.get(Path(parquet)) if parquet is not None else None,
        ) as writer:
            run = stream_run(
                vehicle,
                surface,
                drive,
                duration_s,
                dt_s,
                writer,
                model=model,
                initial=initial,
                record_every=record_every,
                slope_angle_rad=slope_angle_rad,
                chunk_rows=chunk_rows,
                **model_options,
            )
        for part, path in zip(parts, paths):
            os.replace(part, path)
    finally:
        for part in parts:
            part.unlink(missing_ok=True)
    if check_validity:
        from .validity import warn_validity

        warn_validity({k: run.summary.get(k) for k in _VALIDITY_KEYS})
    return StreamedRun(
        summary=run.summary,
        rows=run.rows,
        chunks=run.chunks,
        final_state=run.final_state,
        csv_path=Path(csv) if csv is not None else None,
        parquet_path=Path(parquet) if parquet is not None else None,
    )


_VALIDITY_KEYS = (
    "model",
    "max_adhesion_use",
    "adhesion_exceeded_from_s",
    "valid_model_for_run",
    "stalled",
    "stalled_from_s",
)


def stream_run(
    vehicle: Vehicle | str,
    surface: Surface | str,
    drive: Any,
    duration_s: float,
    dt_s: float,
    writer: TableWriter,
    *,
    model: str = "exact",
    initial: Any = None,
    record_every: int = 1,
    slope_angle_rad: float = 0.0,
    chunk_rows: int | None = None,
    where: str | None = None,
    **model_options: Any,
) -> StreamedRun:
    """Integrate one vehicle in chunks and append each to ``writer`` (the engine of
    :func:`simulate_to_file` and of ``mecanum simulate`` for long runs). A state that
    stops being finite is an error naming the first such time (``where``: the file to name
    in it); the rows before it have been written to the writer's files then, which the
    caller discards."""
    from .simulate import _initial_state, _model_state, build_trajectory, validate_run

    if isinstance(vehicle, str):
        vehicle = vehicle_preset(vehicle)
    if isinstance(surface, str):
        surface = surface_preset(surface)
    spec = get_model(model)
    n_steps = validate_run(duration_s, dt_s, record_every)
    schedule = as_drive(drive)
    if not isinstance(schedule, TorqueSchedule) or schedule.batch_size != 1:
        raise UserInputError(
            "drive", type(drive).__name__, "four torques or one torque schedule (streamed runs)"
        )
    if chunk_rows is None:
        chunk_rows = limits.stream_chunk_rows()
    if chunk_rows < OVERLAP:
        raise UserInputError("chunk_rows", chunk_rows, f"at least {OVERLAP}")
    prep = spec.prepare(vehicle, surface, dt_s, slope_angle_rad, **model_options)
    params = prep.params.row
    state = _model_state(spec, prep.vehicle, _initial_state(initial, 1))
    n_rec = n_steps // record_every + 1

    def times(r0: int, r1: int) -> np.ndarray:  # as simulate(): arange * dt * k, elementwise
        return np.arange(r0, r1) * dt_s * record_every

    t_last = float(times(n_rec - 1, n_rec)[0])
    acc = _SummaryStream(n_rec, t_last, dt_s, spec, times)
    meta = {"slope_angle_rad": slope_angle_rad, **model_options}
    t0 = times(0, 1)
    m0 = schedule.at(t0)[0]
    ctx_t, ctx_s, ctx_m = t0, state.copy(), m0
    ctx_k = np.asarray([spec.initially_stuck(state[0], m0[0], params)])
    first = True
    step = 0
    chunks = 0
    try:
        while first or step < n_steps:
            k = min(chunk_rows * record_every, n_steps - step)
            if k > 0:
                st, sk = spec.run_batch(
                    state,
                    step * dt_s,
                    dt_s,
                    k,
                    record_every,
                    schedule.times_s,
                    schedule.torques_Nm,
                    params[None],
                )
                r0 = step // record_every + 1
                t_new = times(r0, r0 + k // record_every)
                s_new, k_new = st[1:, 0], sk[:, 0]
                if where is not None:
                    limits.require_finite_run(t_new, s_new[:, :6], where)
                m_new = schedule.at(t_new)[0]
            else:  # a run of no step: the initial sample alone
                t_new = np.empty(0)
                s_new = np.empty((0, state.shape[1]))
                k_new = ctx_k[:0]
                m_new = np.empty((0, 4))
            o = 0 if first else ctx_t.size
            tc = np.concatenate([ctx_t, t_new])
            sc = np.concatenate([ctx_s, s_new])
            mc = np.concatenate([ctx_m, m_new])
            kc = np.concatenate([ctx_k, k_new])
            traj = build_trajectory(
                tc, sc, mc, kc, prep.params, prep.vehicle, surface, model, dt_s, "rk4", meta
            )
            cols = traj.to_columns()
            writer.append({n: c[o:] for n, c in cols.items()} if o else cols)
            acc.update(traj, o)
            keep = slice(-OVERLAP, None)
            ctx_t, ctx_s, ctx_m, ctx_k = tc[keep], sc[keep], mc[keep], kc[keep]
            state = np.ascontiguousarray(sc[-1:])
            step += k
            chunks += 1
            first = False
        summary = acc.result(model)
    finally:
        acc.close()
    return StreamedRun(summary=summary, rows=n_rec, chunks=chunks, final_state=state[0])


class _SummaryStream:
    """:meth:`Trajectory.summary` accumulated chunk by chunk (see the module docstring)."""

    def __init__(self, n_rec: int, t_last: float, dt_s: float, spec, times) -> None:
        self.n_rec, self.t_last, self.dt_s, self.spec, self.times = n_rec, t_last, dt_s, spec, times
        self.targets = steady_sample_times(0.0, t_last)
        self.picked: dict[int, tuple[float, float]] = {}  # target -> (speed, |omega|)
        self.rows = 0  # global index of the next new row
        self.sums: dict[str, float] = {}
        self.max_speed = -np.inf
        self.max_use = -np.inf
        self.first_slip: float | None = None
        self.ke0: float | None = None
        self.last: dict[str, Any] = {}
        self.last_moving: int | None = None
        self.wheels = [
            {"stick_times_s": [], "release_times_s": [], "max_holding_use": None} for _ in range(4)
        ]
        fd, name = tempfile.mkstemp(prefix="mecanum-speed-", suffix=".f8")
        self._speed_path = Path(name)
        self._speed = os.fdopen(fd, "wb")

    def close(self) -> None:
        if not self._speed.closed:
            self._speed.close()
        self._speed_path.unlink(missing_ok=True)

    def _cumulate(self, key: str, t: np.ndarray, y: np.ndarray, o: int) -> None:
        # the same sequential sum as Trajectory.cumulative over the whole run
        inc = 0.5 * (y[1:] + y[:-1]) * np.diff(t)
        inc = inc[max(o - 1, 0) :]
        carry = self.sums.get(key, 0.0)
        self.sums[key] = float(np.cumsum(np.concatenate([[carry], inc]))[-1]) if inc.size else carry

    def update(self, tr: Trajectory, o: int) -> None:
        t = tr.t
        speed = tr.speed
        new = slice(o, None)
        g0 = self.rows
        n_new = t.size - o
        speed[new].astype(np.float64).tofile(self._speed)
        for x in self.targets:
            if x in self.picked:
                continue
            i = int(np.searchsorted(t[new], x))
            if i < n_new:
                self.picked[x] = (float(speed[o + i]), float(np.abs(tr.omega[o + i])))
        if n_new:
            self.max_speed = max(self.max_speed, float(np.max(speed[new])))
            self.max_use = max(self.max_use, float(np.max(tr.adhesion_use[new])))
        self._cumulate("distance", t, speed, o)
        self._cumulate("motor", t, tr.motor_power, o)
        self._cumulate("resistance", t, tr.resistance_power, o)
        for k in ("slip", "roller"):
            if f"{k}_power" in tr._derived:
                self._cumulate(k, t, tr._derived[f"{k}_power"], o)
        ke = tr.kinetic_energy
        if self.ke0 is None:
            self.ke0 = float(ke[0])
        slip_any = np.any(tr.slip[new], axis=1)
        if self.first_slip is None and np.any(slip_any):
            self.first_slip = float(t[o + int(np.argmax(slip_any))])
        moving = np.nonzero(~tr.stuck[new])[0]
        if moving.size:
            self.last_moving = g0 + int(moving[-1])
        v = tr.wheel_rates * tr.vehicle.radii_m
        b = tr.breakaway_moment
        for i, w in enumerate(self.wheels):
            s = tr.stuck_wheels[:, i]
            use = np.abs(tr.resistance[:, i]) / b[i] if b[i] > 0 else np.zeros(t.size)
            sticks, releases = stick_slip_transitions(t, s, v[:, i], use, first_new=o)
            w["stick_times_s"] += sticks
            w["release_times_s"] += releases
            held = s[new]
            if np.any(held):
                m = float(np.max(use[new][held]))
                w["max_holding_use"] = (
                    m if w["max_holding_use"] is None else max(w["max_holding_use"], m)
                )
            w["stuck_at_end"] = bool(s[-1])
        self.last = {
            "speed": float(speed[-1]),
            "pose": tr.pose[-1].copy(),
            "twist": tr.twist[-1].copy(),
            "ke": float(ke[-1]),
            "held": bool(tr.stuck[-1]),
            "torqued": bool(np.any(np.abs(tr.torques[-1]) > 0.0)),
        }
        self.rows += n_new

    def _time_to_fraction(self, steady: float, fraction: float) -> float | None:
        """As :func:`~mecanum.trajectory.time_to_fraction` over the speeds on disk."""
        level = fraction * steady
        self._speed.flush()
        y = np.memmap(self._speed_path, dtype=np.float64, mode="r", shape=(self.n_rec,))
        block = 1 << 16
        for a in range(0, self.n_rec, block):
            hit = np.nonzero(y[a : a + block] >= level)[0]
            if hit.size:
                k = a + int(hit[0])
                if k == 0:
                    return float(self.times(0, 1)[0])
                tk = self.times(k - 1, k + 1)
                y0, y1 = y[k - 1], y[k]
                return float(tk[0] + (level - y0) / (y1 - y0) * (tk[1] - tk[0]))
        return None

    def result(self, model: str) -> dict[str, Any]:
        last = self.last
        speed_last = last["speed"]

        def steady(j: int) -> float | None:
            y_last = speed_last if j == 0 else abs(float(last["twist"][2]))
            if self.n_rec < 5 or not np.isfinite(y_last) or abs(y_last) <= 1e-9:
                return None
            y1, y2, y3 = (self.picked[x][j] for x in self.targets)
            return steady_from_samples(y1, y2, y3)

        sv = steady(0)
        reached = sv is not None and abs(speed_last - sv) <= 0.01 * sv
        t23 = self._time_to_fraction(sv, 2.0 / 3.0) if sv is not None else None
        e_motor, e_res = self.sums["motor"], self.sums["resistance"]
        pose, twist = last["pose"], last["twist"]
        exceeded = self.first_slip
        stalled = None
        if last["held"] and last["torqued"]:
            lm = self.last_moving
            stalled = float(self.times(lm + 1, lm + 2)[0]) if lm is not None else 0.0
        if not self.spec.no_slip:
            exceeded = None
        return {
            "model": model,
            "method": "rk4",
            "duration_s": float(self.t_last - 0.0),
            "dt_s": self.dt_s,
            "steady_speed_m_s": sv,
            "steady_speed_reached": reached,
            "final_speed_m_s": speed_last,
            "time_to_two_thirds_steady_s": t23,
            "steady_yaw_rate_rad_s": steady(1),
            "max_speed_m_s": self.max_speed,
            "distance_m": self.sums["distance"],
            "final_pose": {"X_m": float(pose[0]), "Y_m": float(pose[1]), "psi_rad": float(pose[2])},
            "final_twist": {
                "vx_m_s": float(twist[0]),
                "vy_m_s": float(twist[1]),
                "omega_rad_s": float(twist[2]),
            },
            "motor_energy_J": e_motor,
            "resistance_energy_J": e_res,
            "kinetic_energy_change_J": float(last["ke"] - self.ke0),
            "resistance_share_of_motor_energy": (e_res / e_motor) if e_motor > 0 else None,
            "max_adhesion_use": self.max_use,
            "slip_predicted": self.first_slip is not None,
            "first_slip_time_s": self.first_slip,
            **{f"{k}_energy_J": self.sums[k] for k in ("slip", "roller") if k in self.sums},
            "wheel_stick_slip": {
                f"wheel_{i + 1}": {
                    "stick_times_s": w["stick_times_s"],
                    "release_times_s": w["release_times_s"],
                    "stuck_at_end": w["stuck_at_end"],
                    "max_holding_use": w["max_holding_use"],
                }
                for i, w in enumerate(self.wheels)
            },
            "adhesion_exceeded_from_s": exceeded,
            "valid_model_for_run": None if exceeded is None else "slip",
            "stalled": stalled is not None,
            "stalled_from_s": stalled,
        }
