"""Runs under a drive train: torque, wheel-velocity or twist commands through the motors'
limits, compiled (:mod:`mecanum.dynamics.drive_loop`), for every model.

:func:`simulate_drive` is :func:`mecanum.simulate` for a :class:`DriveCommand`; the result
is a :class:`~mecanum.trajectory.Trajectory` whose ``meta["drive"]`` is a
:class:`DriveRecord`: commanded and actual wheel speeds, the motor limit's clips per wheel
with their times, current, electrical power, the energies (electrical, mechanical, copper,
gear) and, with a battery, its state of charge.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Literal

import numpy as np

from .drive import TorqueSchedule
from .drive_modes import (
    SpeedLoopGains,
    TwistDrive,
    WheelVelocityDrive,
    check_loop_stable,
    check_motor_moves,
    speed_loop_gains,
    sustainable_wheel_speed,
)
from .dynamics import drive_loop as DL
from .dynamics.integrate import sample_times
from .dynamics.registry import get_model
from .errors import UserInputError, require_positive
from .kinematics import jacobian
from .motor import Motor
from .simulate import _initial_state, _model_state, build_trajectory, validate_run
from .surface import Surface, surface_preset
from .trajectory import Trajectory
from .validity import warn_validity
from .vehicle import Vehicle, vehicle_preset

DriveMode = Literal["torque", "wheel_velocity", "twist"]
DRIVE_MODES: tuple[str, ...] = ("torque", "wheel_velocity", "twist")
_MODE_CODE = {
    "torque": DL.MODE_TORQUE,
    "wheel_velocity": DL.MODE_WHEEL_VELOCITY,
    "twist": DL.MODE_TWIST,
}
_WIDTH = {"torque": 4, "wheel_velocity": 4, "twist": 3}
_WHAT = {
    "torque": "four torques [N m]",
    "wheel_velocity": "four wheel speeds [rad/s]",
    "twist": "(vx [m/s], vy [m/s], omega [rad/s])",
}


@dataclass(frozen=True)
class DriveCommand:
    """What the drive train is told to do, piecewise linear in time (held outside the knots).

    Attributes:
        mode: "torque" (wheel torques [N m]), "wheel_velocity" (wheel speeds [rad/s],
            per-wheel PI loops) or "twist" (vx, vy [m/s], omega [rad/s] through the inverse
            kinematics and the wheel loops).
        times_s: knot times (K,) [s], non-decreasing (a repeated time makes a step).
        values: (K, 4) torques or wheel speeds, or (K, 3) twists.
        motor: the drive train of every wheel (its limits clip the torques), or None.
        control_period_s: period of the PI loops (default: the step dt_s).
        gains: PI gains (default :func:`~mecanum.drive_modes.speed_loop_gains`).
        max_wheel_speed_rad_s: twist mode: the wheel speed at which all four are scaled
            together (default with a motor: :func:`~mecanum.drive_modes.sustainable_wheel_speed`).
        feedforward: feed the rolling resistance at the commanded speed forward (PI modes).
    """

    mode: DriveMode
    times_s: np.ndarray
    values: np.ndarray
    motor: Motor | None = None
    control_period_s: float | None = None
    gains: SpeedLoopGains | None = None
    max_wheel_speed_rad_s: float | None = None
    feedforward: bool = True

    def __post_init__(self) -> None:
        if self.mode not in DRIVE_MODES:
            raise UserInputError("drive.mode", self.mode, f"one of {', '.join(DRIVE_MODES)}")
        # array methods, not np.all / np.diff: their dispatch was most of a short run's
        # command (~20 us of ~25)
        t = np.asarray(self.times_s, dtype=float)
        if t.ndim == 0:
            t = t.reshape(1)
        v = np.asarray(self.values, dtype=float)
        if v.ndim == 1:
            v = v[None, :]
        w = _WIDTH[self.mode]
        if v.shape != (t.size, w) or not np.isfinite(v).all():
            raise UserInputError(f"drive ({self.mode})", v.tolist(), f"{_WHAT[self.mode]}")
        if t.ndim != 1 or not np.isfinite(t).all() or (t.size > 1 and bool((t[1:] < t[:-1]).any())):
            raise UserInputError("drive.schedule.t_s", t.tolist(), "finite, non-decreasing times")
        object.__setattr__(self, "times_s", t)
        object.__setattr__(self, "values", v)

    @classmethod
    def constant(cls, mode: DriveMode, value: Sequence[float] | np.ndarray, **kw) -> DriveCommand:
        """A constant command (four torques or wheel speeds, or a twist)."""
        return cls(mode, np.zeros(1), np.asarray(value, dtype=float)[None, :], **kw)

    @classmethod
    def from_drive(cls, drive: WheelVelocityDrive) -> DriveCommand | None:
        """A :class:`~mecanum.drive_modes.WheelVelocityDrive` or
        :class:`~mecanum.drive_modes.TwistDrive` as a command for the compiled loop (same
        gains, period, motor, limit), or None when its command is a Python function."""
        knots = drive.command_knots
        if knots is None:
            return None
        return cls(
            "twist" if isinstance(drive, TwistDrive) else "wheel_velocity",
            knots[0],
            knots[1],
            motor=drive.motor,
            control_period_s=drive.period_s,
            gains=drive.gains,
            max_wheel_speed_rad_s=getattr(drive, "max_wheel_speed_rad_s", None),
            feedforward=drive.gains.feedforward,
        )

    @classmethod
    def from_schedule(cls, schedule: TorqueSchedule, motor: Motor | None = None) -> DriveCommand:
        """Torque mode from a :class:`~mecanum.drive.TorqueSchedule` (one vehicle)."""
        if schedule.batch_size != 1:
            raise UserInputError("drive", f"batch of {schedule.batch_size}", "one schedule")
        return cls("torque", schedule.times_s, schedule.torques_Nm[0], motor=motor)


@dataclass(frozen=True)
class DriveRecord:
    """What the drive train did, at the recorded times (SI units; wheel axis last).

    ``command`` (n, 4) commanded wheel speeds [rad/s] (NaN in torque mode); ``rates`` (n, 4)
    actual wheel rates [rad/s]; ``saturated`` (n, 4) the motor limit clipped the wheel in the
    step that ended at the sample; ``current_A`` (n, 4) of that step; ``electrical_energy``
    (n,) cumulative electrical energy of the four wheels [J]; ``energies_J`` (4, 4) per
    wheel for the whole run: electrical, mechanical (at the wheel), copper loss, gear loss;
    ``scale`` (n,) the twist scale (1: as commanded).

    ``command``, ``scale``, ``rates``, ``current_A``, ``electrical_energy`` and
    ``energies_J`` follow from the samples and the command: ``signals`` (the drive loop's)
    derives them on first access, once.
    """

    mode: str
    t: np.ndarray
    saturated: np.ndarray
    signals: Callable[[], dict[str, np.ndarray]] = field(repr=False, compare=False)
    motor: Motor | None = None
    notes: list[str] = field(default_factory=list)

    @cached_property
    def _derived(self) -> dict[str, np.ndarray]:
        return self.signals()

    @property
    def command(self) -> np.ndarray:
        return self._derived["command"]

    @property
    def scale(self) -> np.ndarray:
        return self._derived["scale"]

    @property
    def rates(self) -> np.ndarray:
        return self._derived["rates"]

    @property
    def current_A(self) -> np.ndarray:
        return self._derived["current"]

    @property
    def electrical_energy(self) -> np.ndarray:
        return self._derived["electrical_energy"]

    @property
    def energies_J(self) -> np.ndarray:
        return self._derived["energies"]

    @property
    def power_W(self) -> np.ndarray:
        """(n, 4) electrical power at the samples [W]: u i, u = R i + k_e G w (0 without a
        motor)."""
        if self.motor is None:
            return np.zeros_like(self.current_A)
        m = self.motor
        u = m.resistance_ohm * self.current_A + m.back_emf_V_s_per_rad * m.gear_ratio * self.rates
        return u * self.current_A

    @property
    def electrical_energy_J(self) -> float:
        return float(self.energies_J[:, 0].sum())

    @property
    def mechanical_work_J(self) -> float:
        return float(self.energies_J[:, 1].sum())

    @property
    def copper_loss_J(self) -> float:
        return float(self.energies_J[:, 2].sum())

    @property
    def gear_loss_J(self) -> float:
        return float(self.energies_J[:, 3].sum())

    def state_of_charge(self) -> np.ndarray | None:
        """Battery state of charge (1 = full) along the run, or None without a battery
        (regenerated energy charges it back: our choice, as for a bidirectional driver)."""
        if self.motor is None or self.motor.battery is None:
            return None
        return 1.0 - self.electrical_energy / self.motor.battery.energy_J

    def saturation_intervals(self) -> list[list[tuple[float, float]]]:
        """Per wheel, the intervals (start, end) [s] in which the motor limit clipped it
        (sample times: a clip in the step ending at sample k spans t[k-1] .. t[k])."""
        out = []
        t = self.t
        for i in range(4):
            s = self.saturated[:, i].astype(bool)
            iv: list[tuple[float, float]] = []
            k = 1
            while k < t.size:
                if s[k]:
                    j = k
                    while j + 1 < t.size and s[j + 1]:
                        j += 1
                    iv.append((float(t[k - 1]), float(t[j])))
                    k = j + 1
                else:
                    k += 1
            out.append(iv)
        return out

    def summary(self) -> dict[str, Any]:
        """Headline figures for summary.json."""
        sat = self.saturation_intervals()
        out: dict[str, Any] = {
            "mode": self.mode,
            "saturation": {
                f"wheel_{i + 1}": {
                    "saturated": bool(sat[i]),
                    "intervals_s": [list(x) for x in sat[i]],
                    "time_saturated_s": float(sum(b - a for a, b in sat[i])),
                }
                for i in range(4)
            },
            "twist_scaled": bool(np.any(self.scale < 1.0)),
            "min_twist_scale": float(np.min(self.scale)),
            "notes": list(self.notes),
        }
        if self.mode != "torque":
            err = self.command[-1] - self.rates[-1]
            out["final_wheel_speed_error_rad_s"] = [float(x) for x in err]
        if self.motor is not None:
            out.update(
                # JSON has no infinity: a motor without a current limit says null
                motor={
                    k: (None if isinstance(v, float) and np.isinf(v) else v)
                    for k, v in self.motor.describe().items()
                },
                electrical_energy_J=self.electrical_energy_J,
                mechanical_work_J=self.mechanical_work_J,
                copper_loss_J=self.copper_loss_J,
                gear_loss_J=self.gear_loss_J,
                peak_current_A=float(np.max(np.abs(self.current_A))),
                peak_electrical_power_W=float(np.max(self.power_W.sum(axis=1))),
            )
            soc = self.state_of_charge()
            if soc is not None:
                out["battery_final_state_of_charge"] = float(soc[-1])
                out["battery_energy_used_J"] = self.electrical_energy_J
        return out

    def to_columns(self) -> dict[str, np.ndarray]:
        """Per-sample columns for drive.csv (t_s, per wheel: phi_dot_cmd, phi_dot, saturated,
        current, power; total electrical energy; twist scale; state of charge)."""
        from .columns import col

        cols: dict[str, np.ndarray] = {col("t"): self.t}
        power = self.power_W
        for i in range(4):
            n = i + 1
            cols[col("phi_dot_cmd", n)] = self.command[:, i]
            cols[col("phi_dot", n)] = self.rates[:, i]
            cols[col("saturated", n)] = self.saturated[:, i].astype(int)
            cols[col("current", n)] = self.current_A[:, i]
            cols[col("power", n)] = power[:, i]
        cols[col("electrical_energy")] = self.electrical_energy
        cols[col("twist_scale")] = self.scale
        soc = self.state_of_charge()
        if soc is not None:
            cols[col("state_of_charge")] = soc
        return cols


@functools.lru_cache(maxsize=256)
def _control_row(
    mode: str,
    n_sub: int,
    period_s: float,
    vehicle: Vehicle,
    surface: Surface,
    motor: Motor | None,
    gains: SpeedLoopGains | None,
    max_wheel_speed_rad_s: float | None,
    feedforward: bool,
) -> np.ndarray:
    """The compiled loop's control row (:func:`.dynamics.drive_loop.control_row`, read-only)
    of one drive train on one vehicle (its loads as used) and floor, after the checks that
    refuse it: built once per distinct configuration. The checks, the gains, the inverse
    kinematics and the wheel speed limit are numpy work on 4-vectors, ~0.1 ms, most of a
    short run's set-up (as the model's packed row, :func:`.dynamics.noslip._packed_row`);
    every key is an immutable value. A refusal raises and is not cached (our choice of
    size: the repeated configurations of a study)."""
    if motor is not None:
        check_motor_moves(motor, vehicle, surface)
    kw: dict[str, Any] = {}
    if mode != "torque":
        g = gains or speed_loop_gains(vehicle, period_s)
        check_loop_stable(vehicle, g, period_s)
        pr = vehicle.loads_N * vehicle.radii_m
        wmax = max_wheel_speed_rad_s
        if mode == "twist" and wmax is None and motor is not None:
            wmax = sustainable_wheel_speed(motor, vehicle, surface)
        kw = dict(
            kp=g.kp_Nm_s_per_rad,
            ki=g.ki_Nm_per_rad,
            feedforward=feedforward and g.feedforward,
            ff_k=surface.rolling_K_s_per_m * vehicle.radii_m * pr,
            ff_f0=surface.rolling_F0 * pr,
            jac=jacobian(vehicle),
            max_wheel_speed_rad_s=wmax,
        )
    row = DL.control_row(_MODE_CODE[mode], n_sub, motor=motor, radii_m=vehicle.radii_m, **kw)
    row.flags.writeable = False
    return row


def simulate_drive(
    vehicle: Vehicle | str,
    surface: Surface | str,
    command: DriveCommand,
    duration_s: float,
    dt_s: float = 1e-3,
    *,
    model: str = "exact",
    initial: np.ndarray | Sequence[float] | None = None,
    record_every: int = 1,
    slope_angle_rad: float = 0.0,
    check_validity: bool = True,
    **model_options: Any,
) -> Trajectory:
    """Simulate one vehicle under a drive train (compiled; module docstring).

    Refuses, with one line: a motor that cannot break the vehicle loose (its stall torque
    or its current limit below the breakaway), PI gains unstable at the control period.
    A twist beyond what the wheels reach is scaled (direction kept) and flagged in the
    record (``scale``, ``notes``). Returns a :class:`Trajectory` with ``meta["drive"]``.
    """
    if isinstance(vehicle, str):
        vehicle = vehicle_preset(vehicle)
    if isinstance(surface, str):
        surface = surface_preset(surface)
    spec = get_model(model)
    n_steps = validate_run(duration_s, dt_s, record_every)
    prep = spec.prepare(vehicle, surface, dt_s, slope_angle_rad, **model_options)
    veh = prep.vehicle
    s0 = _model_state(spec, veh, _initial_state(initial, 1))[0]
    c = command
    notes: list[str] = []
    n_sub = 1
    period = dt_s
    if c.mode != "torque":
        period = dt_s if c.control_period_s is None else c.control_period_s
        require_positive("control_period_s", period)
        n_sub = int(round(period / dt_s))
        if n_sub < 1 or abs(n_sub * dt_s - period) > 1e-9 * period:
            raise UserInputError("control_period_s", period, f"a whole multiple of dt_s = {dt_s}")
    key = (c.mode, n_sub, float(period), veh, surface, c.motor, c.gains,
           c.max_wheel_speed_rad_s, c.feedforward)  # fmt: skip
    try:
        row = _control_row(*key)
    except TypeError:  # an unhashable parameter (e.g. a 0-d array in a motor): not cached
        row = _control_row.__wrapped__(*key)
    # the cached row is read-only; the loop takes a writeable one (one array type compiled)
    row = row.copy()
    values = c.values
    if values.shape[1] == 3:  # a twist: (vx, vy, omega, 0) rows for the 4-wide schedule
        values = np.concatenate([values, np.zeros((values.shape[0], 1))], axis=1)
    slip = spec.name == "slip"
    if not slip and not (spec.no_slip and spec.form is not None):  # the 6-state kernel
        raise UserInputError(
            "model", model, "a model of the no-slip family or 'slip' for a drive train"
        )
    out, signals = DL.run_drive_loop(
        slip,
        s0,
        dt_s,
        n_steps,
        record_every,
        prep.params.row,
        row,
        c.times_s,
        values,
    )
    t = sample_times(n_steps, dt_s, record_every)
    smallest = out["smallest_scale"]
    if smallest < 1.0:
        first = float(t[out["first_scaled"]])
        notes.append(
            f"twist beyond what the wheels reach: scaled to {smallest:.3g} of the "
            f"command from t = {first:g} s (direction kept)"
        )
    meta = {"slope_angle_rad": slope_angle_rad, **model_options}
    traj = build_trajectory(
        t, out["states"], out["torques"], out["stuck"], prep.params, veh, surface, model, dt_s,
        "rk4", meta, owned=True,  # the loop's own record: pose and twist are views of it
    )  # fmt: skip
    traj.meta["drive"] = DriveRecord(
        mode=c.mode,
        t=t,
        saturated=out["saturated"],
        signals=signals,
        motor=c.motor,
        notes=notes,
    )
    if check_validity:
        warn_validity(traj.validity(adhesion=False))
    return traj


__all__ = ["DRIVE_MODES", "DriveCommand", "DriveRecord", "simulate_drive"]
