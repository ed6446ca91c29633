"""Velocity-commanded drives: per-wheel PI speed loops and body-twist commands.

Real AGVs and ROS 2 controllers command wheel speeds (ros2_control joint velocity
interfaces) or a body twist (``mecanum_drive_controller``), not torques. Both drives here are
controllers in the sense of :mod:`mecanum.drive`: callables ``(t, state) -> torques`` that
:func:`mecanum.simulate` samples at the start of every control period (zero-order hold,
like a digital drive).

**Wheel-velocity mode** (:class:`WheelVelocityDrive`): for wheel i with measured rate
phi_dot_i = (J nu)_i and command w_i, a discrete PI law with feed-forward of the rolling
resistance at the commanded speed,

    e_i = w_i - phi_dot_i,   I_i += e_i T (only while the output is not saturated),
    M_i = kp e_i + ki I_i + (K R w_i + F0 sgn w_i) P_i R_i,

then clipped to the motor's torque-speed and current limits (:class:`~mecanum.motor.Motor`)
when one is given; every clip is flagged per wheel with its time.

**Twist mode** (:class:`TwistDrive`): the commanded twist becomes wheel speeds by the inverse
kinematics w = J nu (any roller angle, :func:`mecanum.kinematics.jacobian`); when one wheel
would exceed its speed limit all four are scaled by the same factor, so that the commanded
direction (the ratio vx : vy : omega) is kept.

**Gains** (:func:`speed_loop_gains`): from the effective inertia a wheel sees, J_eff =
1 / max_i (J M_gen^-1 J^T)_ii (the lightest wheel, exact model), and a closed-loop bandwidth
omega_c: kp = J_eff omega_c, ki = kp omega_c / 4 (the PI zero a factor four below the
crossover: our choice, about 65 deg of phase margin on an integrating plant). The default
bandwidth is min(30 rad/s, 0.1 / T) (our choice: fast against the vehicle's seconds-long
time constants, slow against the control period). Gains that make the sampled loop unstable
at the chosen period are refused with a one-line error.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .drive import TorqueSchedule
from .dynamics.exact import mass_matrix
from .errors import UserInputError, require_positive
from .kinematics import jacobian
from .motor import Motor
from .surface import Surface
from .vehicle import Vehicle

#: Default speed-loop bandwidth cap [rad/s] (our choice, see the module docstring).
DEFAULT_BANDWIDTH_RAD_S = 30.0

Command = Sequence[float] | np.ndarray | TorqueSchedule | Callable[[float], np.ndarray]


@dataclass(frozen=True)
class SpeedLoopGains:
    """PI gains of a wheel speed loop: kp [N m s/rad], ki [N m/rad], same on every wheel."""

    kp_Nm_s_per_rad: float
    ki_Nm_per_rad: float
    feedforward: bool = True


@functools.lru_cache(maxsize=256)
def effective_wheel_inertia(vehicle: Vehicle) -> float:
    """Smallest inertia a single wheel's torque accelerates [kg m^2]: 1 / max_i (J M^-1 J^T)_ii
    (exact model; the wheel whose rate responds fastest to its own torque)."""
    j = jacobian(vehicle)
    w = j @ np.linalg.solve(mass_matrix(vehicle), j.T)
    return float(1.0 / np.max(np.diag(w)))


def _loop_radius(j_eff: float, gains: SpeedLoopGains, period_s: float) -> float:
    """Spectral radius of the sampled PI loop on the integrating plant J_eff phi_ddot = M
    (zero-order hold over ``period_s``): states (rate error, integral)."""
    a = period_s / j_eff
    kp, ki = gains.kp_Nm_s_per_rad, gains.ki_Nm_per_rad
    # e[k+1] = e[k] - a (kp e[k] + ki (I[k] + T e[k]));  I[k+1] = I[k] + T e[k]
    m11, m12, m21, m22 = 1.0 - a * (kp + ki * period_s), -a * ki, period_s, 1.0
    # eigenvalues of the 2 x 2 matrix in closed form: tr/2 +- sqrt(tr^2/4 - det)
    half_tr = 0.5 * (m11 + m22)
    det = m11 * m22 - m12 * m21
    disc = half_tr * half_tr - det
    if disc >= 0.0:
        root = float(np.sqrt(disc))
        return max(abs(half_tr + root), abs(half_tr - root))
    return float(np.sqrt(det))  # a complex pair: |lambda|^2 = det


def speed_loop_gains(
    vehicle: Vehicle,
    period_s: float,
    bandwidth_rad_s: float | None = None,
) -> SpeedLoopGains:
    """PI gains derived from the vehicle for a control period [s] (module docstring)."""
    period = require_positive("control_period_s", period_s)
    wc = min(DEFAULT_BANDWIDTH_RAD_S, 0.1 / period) if bandwidth_rad_s is None else bandwidth_rad_s
    require_positive("bandwidth_rad_s", wc)
    kp = effective_wheel_inertia(vehicle) * wc
    return SpeedLoopGains(kp_Nm_s_per_rad=kp, ki_Nm_per_rad=kp * wc / 4.0)


def check_loop_stable(vehicle: Vehicle, gains: SpeedLoopGains, period_s: float) -> None:
    """Refuse gains whose sampled loop is unstable at this period (a one-line error)."""
    rho = _loop_radius(effective_wheel_inertia(vehicle), gains, period_s)
    if not rho < 1.0:
        raise UserInputError(
            "speed loop gains",
            f"kp = {gains.kp_Nm_s_per_rad:g}, ki = {gains.ki_Nm_per_rad:g}",
            f"gains stable at a control period of {period_s:g} s (loop radius {rho:.3g} >= 1; "
            "lower kp or shorten the period)",
        )


def _command_knots(command: Command) -> tuple[np.ndarray, np.ndarray] | None:
    """(times, values) of a constant or scheduled command (for the compiled loop), or None
    for a Python function of time."""
    if isinstance(command, TorqueSchedule):
        return command.times_s, command.torques_Nm[0]
    if callable(command):
        return None
    return np.zeros(1), np.asarray(command, dtype=float)[None, :]


def check_motor_moves(motor: Motor, vehicle: Vehicle, surface: Surface) -> None:
    """Refuse a motor that cannot break the vehicle loose: the highest wheel torque at rest
    (supply and current limits) must exceed the largest breakaway moment F0 P R (one line
    naming the limit that is too low: the current limit, or the motor itself)."""
    need = float(np.max(surface.rolling_F0 * vehicle.loads_N * vehicle.radii_m))
    have = motor.stall_wheel_torque_Nm
    if have > need:
        return
    g, eta, kt = motor.gear_ratio, motor.gear_efficiency, motor.torque_constant_Nm_per_A
    supply_only = g * eta * kt * motor.supply_voltage_V / motor.resistance_ohm
    if supply_only > need:  # the driver's current limit is what stops it
        i_need = need / (g * eta * kt)
        raise UserInputError(
            "motor.current_limit_A",
            motor.current_limit_A,
            f"above the breakaway current {i_need:.3g} A (F0 P R = {need:.3g} N m at the "
            "wheel; the vehicle cannot start)",
        )
    raise UserInputError(
        "motor",
        f"stall wheel torque {have:.3g} N m",
        f"more than the breakaway moment {need:.3g} N m (the motor cannot move the vehicle)",
    )


def _command_function(command: Command, name: str) -> Callable[[float], np.ndarray]:
    """A command as a function of time returning (4,) or (3,) values."""
    if isinstance(command, TorqueSchedule):  # the schedule type serves any 4-vector
        return lambda t: command.at(t)[0, 0]
    if callable(command):
        return lambda t: np.asarray(command(t), dtype=float)
    value = np.asarray(command, dtype=float)
    if not np.all(np.isfinite(value)):
        raise UserInputError(name, value.tolist(), "finite numbers")
    return lambda t: value


@dataclass
class DriveLog:
    """What a velocity drive did, per control period: times [s], commanded wheel speeds
    [rad/s], torques [N m] and whether the motor limit clipped each wheel."""

    t: list[float] = field(default_factory=list)
    command: list[np.ndarray] = field(default_factory=list)
    torques: list[np.ndarray] = field(default_factory=list)
    saturated: list[np.ndarray] = field(default_factory=list)
    scale: list[float] = field(default_factory=list)

    def saturation_times(self) -> list[list[float]]:
        """For each wheel, the control times [s] at which the motor limit clipped it."""
        sat = np.array(self.saturated, dtype=bool).reshape(-1, 4)
        t = np.asarray(self.t)
        return [t[sat[:, i]].tolist() for i in range(4)]


class WheelVelocityDrive:
    """Per-wheel PI speed loops (module docstring). A stateful controller: build a new one,
    or call :meth:`reset`, for every run.

    Args:
        vehicle, surface: the vehicle driven (wheel rates from its kinematics) and the floor
            (feed-forward of the rolling resistance).
        command: wheel speeds [rad/s], four numbers, a :class:`~mecanum.drive.TorqueSchedule`
            of speeds, or a function of time.
        period_s: the control period the loop is sampled at (pass the same to ``simulate``
            as ``control_period_s``; default there is dt_s).
        gains: PI gains (default: :func:`speed_loop_gains`).
        motor: optional drive train on every wheel; its torque-speed and current limits clip
            the output.
    """

    def __init__(
        self,
        vehicle: Vehicle,
        surface: Surface,
        command: Command,
        period_s: float,
        gains: SpeedLoopGains | None = None,
        motor: Motor | None = None,
    ) -> None:
        self.vehicle = vehicle
        self.period_s = require_positive("control_period_s", period_s)
        self.gains = gains or speed_loop_gains(vehicle, period_s)
        check_loop_stable(vehicle, self.gains, self.period_s)
        self.motor = motor
        self._jac = jacobian(vehicle)
        self._command = _command_function(command, "drive.wheel_speeds_rad_s")
        self._knots = _command_knots(command)
        self._surface = surface
        if motor is not None:
            check_motor_moves(motor, vehicle, surface)
        pr = vehicle.loads_N * vehicle.radii_m
        self._ff_k = surface.rolling_K_s_per_m * vehicle.radii_m * pr
        self._ff_f0 = surface.rolling_F0 * pr
        self.reset()

    @property
    def command_knots(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(times [s], values) of a constant or scheduled command, or None for a Python
        function of time (:meth:`mecanum.drive_sim.DriveCommand.from_drive` reads it)."""
        return self._knots

    def reset(self) -> None:
        """Clear the integrators and the log."""
        self._integral = np.zeros(4)
        self.log = DriveLog()

    def wheel_command(self, t: float) -> tuple[np.ndarray, float]:
        """Commanded wheel speeds [rad/s] at t and the scale applied to them (1 here)."""
        w = self._command(t)
        if w.shape != (4,):
            raise UserInputError("wheel speed command", w.tolist(), "four wheel speeds [rad/s]")
        return w, 1.0

    def __call__(self, t: float, state: np.ndarray) -> np.ndarray:
        w_cmd, scale = self.wheel_command(t)
        rates = self._jac @ np.asarray(state, dtype=float)[3:6]
        e = w_cmd - rates
        g = self.gains
        ff = self._ff_k * w_cmd + self._ff_f0 * np.sign(w_cmd) if g.feedforward else 0.0
        trial = g.kp_Nm_s_per_rad * e + g.ki_Nm_per_rad * (self._integral + e * self.period_s)
        m = trial + ff
        if self.motor is not None:
            m, sat = self.motor.saturate(m, rates)
        else:
            sat = np.zeros(4, dtype=bool)
        # conditional integration (anti-windup): a clipped wheel keeps its integral
        self._integral = np.where(sat, self._integral, self._integral + e * self.period_s)
        log = self.log
        log.t.append(float(t))
        log.command.append(w_cmd)
        log.torques.append(m)
        log.saturated.append(sat)
        log.scale.append(scale)
        return m


#: Share of the motor's torque reserve at rest kept for control at the speed limit (our
#: choice: a loop with no headroom at its limit cannot hold the commanded direction).
CONTROL_RESERVE = 0.25


def sustainable_wheel_speed(
    motor: Motor, vehicle: Vehicle, surface: Surface, reserve: float = CONTROL_RESERVE
) -> float:
    """Highest wheel speed [rad/s] at which the motor still has ``reserve`` of its torque
    reserve over the rolling resistance, hi(w) - M_res(w) >= reserve (hi(0) - M_res(0)),
    M_res(w) = (K R w + F0) P R with the largest wheel load (bisection on the motor's
    torque-speed limit; the no-load speed when even that is not reached)."""
    pr = float(np.max(vehicle.loads_N * vehicle.radii_m))
    r = float(np.max(vehicle.radii_m))
    # M_res(w) = a + b w; hi(w) = G eta min(k_t i_max, k_t (U - k_e G w) / R) for w >= 0
    # (driving quadrant): a concave, piecewise-linear margin, solved piece by piece
    a = surface.rolling_F0 * pr
    b = surface.rolling_K_s_per_m * r * pr
    g, eta = motor.gear_ratio, motor.gear_efficiency
    kt, ke, res = motor.torque_constant_Nm_per_A, motor.back_emf_V_s_per_rad, motor.resistance_ohm
    u, imax = motor.supply_voltage_V, motor.current_limit_A
    margin0 = float(motor.torque_limits(0.0)[1]) - a
    need = reserve * margin0
    if need <= 0.0 or margin0 <= 0.0:
        raise UserInputError(
            "motor",
            f"stall wheel torque {motor.stall_wheel_torque_Nm:.3g} N m",
            f"more than the breakaway moment {a:.3g} N m (the motor cannot move the vehicle)",
        )
    w0 = motor.no_load_wheel_speed_rad_s
    w_cross = max(0.0, (u - res * imax) / (ke * g)) if np.isfinite(imax) else 0.0
    if np.isfinite(imax) and w_cross > 0.0:  # current-limited piece: G eta k_t i_max
        w = (g * eta * kt * imax - a - need) / b if b > 0 else np.inf
        if w <= w_cross:
            return float(max(w, 0.0))
    # back-EMF piece: G eta k_t (U - k_e G w) / R - a - b w = need
    slope = g * eta * kt * ke * g / res + b
    w = (g * eta * kt * u / res - a - need) / slope
    return float(min(max(w, 0.0), w0))


class TwistDrive(WheelVelocityDrive):
    """Body-twist command (vx, vy, omega) [m/s, m/s, rad/s] through the inverse kinematics
    and the wheel speed loops, scaled together at the wheel speed limit (module docstring).

    ``max_wheel_speed_rad_s`` defaults, with a motor, to :func:`sustainable_wheel_speed`
    (no limit without one)."""

    def __init__(
        self,
        vehicle: Vehicle,
        surface: Surface,
        twist: Command,
        period_s: float,
        gains: SpeedLoopGains | None = None,
        motor: Motor | None = None,
        max_wheel_speed_rad_s: float | None = None,
    ) -> None:
        super().__init__(vehicle, surface, np.zeros(4), period_s, gains, motor)
        self._twist = _command_function(twist, "drive.twist")
        self._knots = _command_knots(twist)
        if max_wheel_speed_rad_s is None and motor is not None:
            max_wheel_speed_rad_s = sustainable_wheel_speed(motor, vehicle, surface)
        self.max_wheel_speed_rad_s = (
            None
            if max_wheel_speed_rad_s is None
            else require_positive("max_wheel_speed_rad_s", max_wheel_speed_rad_s)
        )

    def wheel_command(self, t: float) -> tuple[np.ndarray, float]:
        nu = self._twist(t)
        if nu.shape != (3,):
            raise UserInputError("twist command", nu.tolist(), "(vx, vy, omega)")
        w = self._jac @ nu
        scale = 1.0
        top = float(np.max(np.abs(w)))
        if self.max_wheel_speed_rad_s is not None and top > self.max_wheel_speed_rad_s:
            scale = self.max_wheel_speed_rad_s / top
        return w * scale, scale
