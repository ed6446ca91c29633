"""The scenario file (TOML): schema, defaults, and one-line errors.

```toml
model = "exact"                      # or "paper"
duration_s = 25.0
dt_s = 0.001

[vehicle]
preset = "paper-table-1"             # the keys below override the preset
roller_angle_deg = 45.0              # one number, or four (wheels 1..4)

[surface]
preset = "concrete"                  # or a name from `library` / --surfaces

[drive]
torques_Nm = [0.1, 0.1, 0.1, 0.1]    # constant; or a schedule:
# [[drive.schedule]]  t_s = 0.0  torques_Nm = [...]

[initial]                            # optional, all zero by default
```

Every table forbids unknown keys. :func:`load_scenario` turns any schema violation into a
:class:`~mecanum.errors.UserInputError` naming the key, the value and what is allowed.
Subclass :class:`Scenario` to add tables (the tracking command adds ``[reference]`` and
``[controller]``).
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal, TypeVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from .drive import TorqueSchedule
from .dynamics.registry import get_model, model_names
from .errors import UserInputError
from .motor import RPM, Battery, Motor
from .surface import Surface, load_surface_library, surface_preset
from .vehicle import G_STANDARD, PAPER_TABLE_1, Vehicle, vehicle_from_table

Finite = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]

#: Largest initial position |X|, |Y| [m] (our choice: beyond 1e6 m the float64 positions keep
#: only ~1e-10 m resolution, and no floor is that large).
MAX_INITIAL_POSITION_M = 1e6
#: Largest initial speed |vx|, |vy| [m/s] (our choice: 17x the paper's 1.17 m/s; faster is
#: not an AGV on a floor, and the fixed-step integration stays stable up to it at dt_s = 0.05).
MAX_INITIAL_SPEED_M_S = 20.0
#: Largest initial yaw rate |omega| [rad/s] (our choice, as for the speed: omega dt_s <= 1).
MAX_INITIAL_YAW_RATE_RAD_S = 20.0
#: Longest title (characters; our choice: a plot title on one line).
MAX_TITLE_CHARS = 200


#: The scenario's ``model``: a name of :data:`mecanum.dynamics.MODELS`.


class _Table(BaseModel):
    # strict: a TOML true or "6.6" is not a number (lax mode would turn them into 1.0 and 6.6)
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


def _one_or_four(v: Any, name: str, lo: float | None = None, hi: float | None = None) -> Any:
    vals = v if isinstance(v, list) else [v]
    if len(vals) not in (1, 4):
        raise ValueError(f"one number or four (wheels 1..4) for {name}")
    for x in vals:
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
            raise ValueError(f"finite numbers for {name}")
        if lo is not None and x <= lo:
            raise ValueError(f"numbers > {lo} for {name}")
        if hi is not None and x > hi:
            raise ValueError(f"numbers <= {hi:g} for {name}")
    return v


# Physical ranges of the vehicle and floor keys. Our choice: every wheeled vehicle and floor
# we can think of lies well inside them, and outside them the float64 model loses its digits
# (a 1e153 m wheel radius squared overflows, a 1e-300 kg wheel makes the mass matrix
# singular).
Length = Annotated[float, Field(ge=1e-3, le=100.0, allow_inf_nan=False)]
Mass = Annotated[float, Field(ge=1e-3, le=1e5, allow_inf_nan=False)]
WheelMass = Annotated[float, Field(ge=0, le=1e4, allow_inf_nan=False)]
Inertia = Annotated[float, Field(ge=1e-9, le=1e7, allow_inf_nan=False)]
MAX_WHEEL_LOAD_N = 1e6
MAX_SPIN_INERTIA_KGM2 = 1e4
RollingK = Annotated[float, Field(ge=0, le=10.0, allow_inf_nan=False)]
RollingF0 = Annotated[float, Field(ge=0, le=10.0, allow_inf_nan=False)]
Adhesion = Annotated[float, Field(gt=0, le=10.0, allow_inf_nan=False)]
#: Largest wheel torque [N m] (our choice: 10^4 times the paper's 0.1 N m).
Torque = Annotated[float, Field(ge=-1e3, le=1e3, allow_inf_nan=False)]


class VehicleTable(_Table):
    """[vehicle]: a preset or a vehicle file, and overrides (SI units, angles in degrees).

    Without ``preset`` and ``file`` the keys not given are taken from the paper's vehicle
    and listed as inherited (:func:`mecanum.vehicle.inherited_keys`); ``file`` is a vehicle
    file (``name`` plus a [vehicle] table) relative to the scenario.
    """

    preset: Literal["paper-table-1"] | None = None
    file: str | None = None
    roller_angle_deg: float | list[float] | None = None
    mass_kg: Mass | None = None
    wheel_mass_kg: WheelMass | None = None
    body_length_m: Length | None = None
    body_width_m: Length | None = None
    wheel_radius_m: Length | None = None
    wheel_width_m: Length | None = None
    half_wheelbase_m: Length | None = None
    half_track_m: Length | None = None
    yaw_inertia_kgm2: Inertia | None = None
    wheel_spin_inertia_kgm2: float | list[float] | None = None
    wheel_load_N: float | list[float] | None = None

    @model_validator(mode="after")
    def _one_base(self) -> VehicleTable:
        if self.preset is not None and self.file is not None:
            raise ValueError("preset or file, not both")
        return self

    @field_validator("roller_angle_deg")
    @classmethod
    def _angles(cls, v: Any) -> Any:
        if v is None:
            return v
        _one_or_four(v, "roller_angle_deg")
        for x in v if isinstance(v, list) else [v]:
            if not 0.0 <= x <= 89.0:
                raise ValueError("angles with 0 <= angle <= 89 degrees")
        return v

    @field_validator("wheel_spin_inertia_kgm2", "wheel_load_N")
    @classmethod
    def _positive_per_wheel(cls, v: Any, info: Any) -> Any:
        hi = MAX_WHEEL_LOAD_N if info.field_name == "wheel_load_N" else MAX_SPIN_INERTIA_KGM2
        return v if v is None else _one_or_four(v, info.field_name, lo=0.0, hi=hi)


class SurfaceTable(_Table):
    """[surface]: a preset (or a name in ``library``) and overrides."""

    preset: str = "concrete"
    library: str | None = None
    rolling_K_s_per_m: RollingK | None = None
    rolling_F0: RollingF0 | None = None
    adhesion_longitudinal: Adhesion | None = None
    adhesion_lateral: Adhesion | None = None


#: Largest commanded wheel speed [rad/s] (our choice: 1000 rad/s is 50 m/s on a 0.05 m wheel).
MAX_WHEEL_SPEED_RAD_S = 1e3
WheelSpeed = Annotated[
    float, Field(ge=-MAX_WHEEL_SPEED_RAD_S, le=MAX_WHEEL_SPEED_RAD_S, allow_inf_nan=False)
]
#: Largest commanded body speed |vx|, |vy| [m/s] and yaw rate [rad/s] (as the initial state).
TwistSpeed = Annotated[
    float, Field(ge=-MAX_INITIAL_SPEED_M_S, le=MAX_INITIAL_SPEED_M_S, allow_inf_nan=False)
]


class ScheduleKnot(_Table):
    """One knot of a piecewise-linear schedule: torques (torque mode), wheel speeds
    (wheel_velocity mode) or a twist (twist mode; missing components are 0)."""

    t_s: NonNegative
    torques_Nm: list[Torque] | None = None
    wheel_speeds_rad_s: list[WheelSpeed] | None = None
    vx_m_s: TwistSpeed | None = None
    vy_m_s: TwistSpeed | None = None
    omega_rad_s: TwistSpeed | None = None

    @field_validator("torques_Nm", "wheel_speeds_rad_s")
    @classmethod
    def _four(cls, v: list[float] | None) -> list[float] | None:
        if v is not None and len(v) != 4:
            raise ValueError("four numbers (wheels 1..4)")
        return v


_KNOT_KEYS = {
    "torque": ("torques_Nm",),
    "wheel_velocity": ("wheel_speeds_rad_s",),
    "twist": ("vx_m_s", "vy_m_s", "omega_rad_s"),
}


class DriveTable(_Table):
    """[drive]: the mode and its command, constant or a schedule (exactly one of the two).

    * ``mode = "torque"`` (default): ``torques_Nm`` [N m] or knots with ``torques_Nm``;
    * ``mode = "wheel_velocity"``: ``wheel_speeds_rad_s`` or knots with it (per-wheel PI);
    * ``mode = "twist"``: ``vx_m_s``, ``vy_m_s``, ``omega_rad_s`` (missing: 0) or knots with
      them (inverse kinematics, then the wheel loops).

    Options of the two velocity modes: ``control_period_s`` (default dt_s), ``kp_Nm_s_per_rad``
    and ``ki_Nm_per_rad`` (default derived from the vehicle, :func:`mecanum.speed_loop_gains`),
    ``bandwidth_rad_s`` (for the derived gains), ``feedforward`` and, for twists,
    ``max_wheel_speed_rad_s`` (default with a [motor]: the sustainable wheel speed).
    """

    mode: Literal["torque", "wheel_velocity", "twist"] = "torque"
    torques_Nm: list[Torque] | None = None
    wheel_speeds_rad_s: list[WheelSpeed] | None = None
    vx_m_s: TwistSpeed | None = None
    vy_m_s: TwistSpeed | None = None
    omega_rad_s: TwistSpeed | None = None
    schedule: list[ScheduleKnot] | None = None
    control_period_s: Annotated[float, Field(gt=0, le=1.0, allow_inf_nan=False)] | None = None
    kp_Nm_s_per_rad: Annotated[float, Field(ge=0, le=1e4, allow_inf_nan=False)] | None = None
    ki_Nm_per_rad: Annotated[float, Field(ge=0, le=1e6, allow_inf_nan=False)] | None = None
    bandwidth_rad_s: Annotated[float, Field(gt=0, le=1e4, allow_inf_nan=False)] | None = None
    feedforward: bool = True
    max_wheel_speed_rad_s: (
        Annotated[float, Field(gt=0, le=MAX_WHEEL_SPEED_RAD_S, allow_inf_nan=False)] | None
    ) = None

    @field_validator("torques_Nm", "wheel_speeds_rad_s")
    @classmethod
    def _four(cls, v: list[float] | None) -> list[float] | None:
        if v is not None and len(v) != 4:
            raise ValueError("four numbers (wheels 1..4)")
        return v

    @model_validator(mode="after")
    def _exactly_one(self) -> DriveTable:
        mine = _KNOT_KEYS[self.mode]
        others = [k for m, keys in _KNOT_KEYS.items() if m != self.mode for k in keys]
        wrong = [k for k in others if getattr(self, k) is not None]
        if wrong:
            raise ValueError(f"{wrong[0]} belongs to another mode (mode = {self.mode!r})")
        constant = any(getattr(self, k) is not None for k in mine)
        if constant == (self.schedule is not None):
            raise ValueError(
                f"exactly one of {' / '.join(mine)} or [[drive.schedule]] (mode = {self.mode!r})"
            )
        if self.schedule is not None:
            ts = [k.t_s for k in self.schedule]
            if any(b < a for a, b in zip(ts[:-1], ts[1:])):
                raise ValueError("schedule times t_s in non-decreasing order")
            for n, knot in enumerate(self.schedule):
                has = [k for k in _KNOT_KEYS[self.mode] if getattr(knot, k) is not None]
                bad = [k for k in others if getattr(knot, k) is not None]
                if bad or not has:
                    raise ValueError(
                        f"schedule knot {n}: {' / '.join(mine)} (mode = {self.mode!r})"
                    )
        if self.mode == "torque":
            opts = ("control_period_s", "kp_Nm_s_per_rad", "ki_Nm_per_rad", "bandwidth_rad_s")
            used = [k for k in opts if getattr(self, k) is not None]
            if used:
                raise ValueError(f"{used[0]} is for the velocity modes, not mode = 'torque'")
        if (self.kp_Nm_s_per_rad is None) != (self.ki_Nm_per_rad is None):
            raise ValueError("kp_Nm_s_per_rad and ki_Nm_per_rad together")
        if self.max_wheel_speed_rad_s is not None and self.mode != "twist":
            raise ValueError("max_wheel_speed_rad_s is for mode = 'twist'")
        return self

    def knots(self) -> tuple[np.ndarray, np.ndarray]:
        """(times (K,) [s], values (K, 4) or (K, 3)) of the command in SI units."""

        def row(obj: Any) -> list[float]:
            if self.mode == "twist":
                return [getattr(obj, k) or 0.0 for k in _KNOT_KEYS["twist"]]
            return list(getattr(obj, _KNOT_KEYS[self.mode][0]))

        if self.schedule is None:
            return np.zeros(1), np.array([row(self)])
        return np.array([k.t_s for k in self.schedule]), np.array([row(k) for k in self.schedule])


_DATASHEET = ("stall_torque_Nm", "no_load_speed_rpm", "voltage_V")
_CONSTANTS = ("torque_constant_Nm_per_A", "resistance_ohm", "voltage_V")
MotorPos = Annotated[float, Field(gt=0, allow_inf_nan=False, strict=True)]


class MotorTable(_Table):
    """[motor]: one wheel's DC motor and gearbox (see :class:`mecanum.motor.Motor`), by data
    sheet (stall torque, no-load speed in rpm, voltage) or by constants (torque constant,
    resistance, speed constant in rpm/V, voltage); rpm only at this boundary."""

    stall_torque_Nm: MotorPos | None = None
    no_load_speed_rpm: MotorPos | None = None
    stall_current_A: MotorPos | None = None
    torque_constant_Nm_per_A: MotorPos | None = None
    resistance_ohm: MotorPos | None = None
    speed_constant_rpm_per_V: MotorPos | None = None
    voltage_V: MotorPos | None = None
    current_limit_A: MotorPos | None = None
    gear_ratio: MotorPos = 1.0
    gear_efficiency: Annotated[float, Field(gt=0, le=1, allow_inf_nan=False, strict=True)] = 1.0
    battery_voltage_V: MotorPos | None = None
    battery_capacity_Ah: MotorPos | None = None
    name: str = "motor"

    @model_validator(mode="after")
    def _one_form(self) -> MotorTable:
        sheet = all(getattr(self, k) is not None for k in _DATASHEET)
        const = all(getattr(self, k) is not None for k in _CONSTANTS)
        if sheet == const:
            raise ValueError(
                "either stall_torque_Nm, no_load_speed_rpm and voltage_V, or "
                "torque_constant_Nm_per_A, resistance_ohm and voltage_V"
            )
        if (self.battery_voltage_V is None) != (self.battery_capacity_Ah is None):
            raise ValueError("battery_voltage_V and battery_capacity_Ah together")
        return self

    def build(self) -> Motor:
        """The :class:`~mecanum.motor.Motor` this table describes."""
        battery = (
            Battery(self.battery_voltage_V, self.battery_capacity_Ah)
            if self.battery_voltage_V is not None and self.battery_capacity_Ah is not None
            else None
        )
        common: dict[str, Any] = dict(
            current_limit_A=self.current_limit_A or float("inf"),
            gear_ratio=self.gear_ratio,
            gear_efficiency=self.gear_efficiency,
            battery=battery,
            name=self.name,
        )
        if self.stall_torque_Nm is not None:
            return Motor.from_stall(
                stall_torque_Nm=self.stall_torque_Nm,
                no_load_speed_rad_s=self.no_load_speed_rpm * RPM,  # type: ignore[operator]
                voltage_V=self.voltage_V,  # type: ignore[arg-type]
                stall_current_A=self.stall_current_A,
                **common,
            )
        kv = self.speed_constant_rpm_per_V
        return Motor.from_constants(
            torque_constant_Nm_per_A=self.torque_constant_Nm_per_A,  # type: ignore[arg-type]
            resistance_ohm=self.resistance_ohm,  # type: ignore[arg-type]
            voltage_V=self.voltage_V,  # type: ignore[arg-type]
            speed_constant_rad_s_per_V=None if kv is None else kv * RPM,
            **common,
        )


InitialPosition = Annotated[
    float, Field(ge=-MAX_INITIAL_POSITION_M, le=MAX_INITIAL_POSITION_M, allow_inf_nan=False)
]
InitialAngle = Annotated[float, Field(ge=-1e6, le=1e6, allow_inf_nan=False)]
InitialSpeed = Annotated[
    float, Field(ge=-MAX_INITIAL_SPEED_M_S, le=MAX_INITIAL_SPEED_M_S, allow_inf_nan=False)
]
InitialYawRate = Annotated[
    float,
    Field(ge=-MAX_INITIAL_YAW_RATE_RAD_S, le=MAX_INITIAL_YAW_RATE_RAD_S, allow_inf_nan=False),
]


class InitialTable(_Table):
    """[initial]: initial pose and body twist (bounds: see MAX_INITIAL_*, our choices)."""

    X_m: InitialPosition = 0.0
    Y_m: InitialPosition = 0.0
    psi_deg: InitialAngle = 0.0
    vx_m_s: InitialSpeed = 0.0
    vy_m_s: InitialSpeed = 0.0
    omega_rad_s: InitialYawRate = 0.0


class Scenario(_Table):
    """A simulation scenario (top level of the TOML file)."""

    model: str = "exact"
    duration_s: Positive = 25.0
    dt_s: Annotated[float, Field(gt=0, le=0.05, allow_inf_nan=False)] = 1e-3
    record_every: Annotated[int, Field(ge=1)] = 1
    paper_resistance: Literal["pattern", "literal"] = "pattern"
    title: Annotated[str, Field(max_length=MAX_TITLE_CHARS)] | None = None
    #: no [vehicle] table: the paper's vehicle (named, so nothing counts as inherited)
    vehicle: VehicleTable = VehicleTable(preset="paper-table-1")
    surface: SurfaceTable = SurfaceTable()
    drive: DriveTable = DriveTable(torques_Nm=[0.1, 0.1, 0.1, 0.1])
    motor: MotorTable | None = None
    initial: InitialTable = InitialTable()
    #: folder of the scenario file, for relative paths (set by load_scenario)
    base_dir: str = Field(default=".", exclude=True)

    #: Whether this schema uses a [motor] table; a subclass that does not (tracking) refuses
    #: one instead of ignoring it. Subclasses that use it set USES_MOTOR = True themselves.
    USES_MOTOR: ClassVar[bool] = True

    @model_validator(mode="after")
    def _motor_used(self) -> Scenario:
        if self.motor is not None and not (
            type(self) is Scenario or "USES_MOTOR" in type(self).__dict__
        ):
            raise ValueError("[motor] is not used by this command")
        return self

    @field_validator("model")
    @classmethod
    def _known_model(cls, v: str) -> str:
        names = model_names()
        if v not in names:
            raise ValueError(f"one of {', '.join(names)}")
        return v

    def check_steps(self, where: str = "scenario") -> int:
        """The number of steps; :class:`UserInputError` (naming the key) unless duration_s
        is a whole multiple of dt_s, record_every divides the steps and the recorded run
        fits the memory limit (:mod:`mecanum.limits`)."""
        from .limits import check_run_memory

        try:
            check_run_memory(
                self.duration_s, self.dt_s, self.record_every, streamable=type(self) is Scenario
            )
        except UserInputError as e:
            raise UserInputError(e.field, e.value, e.allowed, where=where) from None
        n = round(self.duration_s / self.dt_s)
        if abs(n * self.dt_s - self.duration_s) > 1e-9 * max(1.0, self.duration_s):
            raise UserInputError(
                "duration_s",
                self.duration_s,
                f"a whole multiple of dt_s = {self.dt_s}",
                where=where,
            )
        if n % self.record_every:
            raise UserInputError(
                "record_every", self.record_every, f"a divisor of the {n} steps", where=where
            )
        return n

    # ---- builders -------------------------------------------------------------------
    def build_vehicle(self) -> Vehicle:
        """The vehicle: preset values, overridden by the keys given (see module doc).

        Without ``yaw_inertia_kgm2`` the yaw inertia is computed from the box body and the
        wheels (paper eq. 14, :func:`mecanum.vehicle.box_yaw_inertia`); without
        ``wheel_load_N`` the load is the preset's (paper Table 1, 16.17 N) unless the mass
        was changed, then the static m g / 4.
        """
        return build_vehicle(self.vehicle, self.base_dir)

    def build_surface(self, library: dict[str, Surface] | None = None) -> Surface:
        """The surface: preset (or library entry), overridden by the keys given."""
        lib = dict(library or {})
        if self.surface.library:
            path = Path(self.surface.library)
            if not path.is_absolute():
                path = Path(self.base_dir) / path
            try:
                lib = {**load_surface_library(path), **lib}
            except UserInputError as e:
                if e.field != "--surfaces":
                    raise
                raise UserInputError("[surface] library", self.surface.library, e.allowed) from None
        base = surface_preset(self.surface.preset, lib)
        over = {
            k: getattr(self.surface, k)
            for k in (
                "rolling_K_s_per_m",
                "rolling_F0",
                "adhesion_longitudinal",
                "adhesion_lateral",
            )
            if getattr(self.surface, k) is not None
        }
        if not over:
            return base
        vals = {**base.describe(), **over}
        vals.pop("name")
        prov = dict(base.provenance)
        prov["overrides"] = f"scenario file: {sorted(over)}"
        return Surface(name=base.name, provenance=prov, **vals)

    def build_motor(self) -> Motor | None:
        """The [motor] table as a :class:`~mecanum.motor.Motor`, or None."""
        return None if self.motor is None else self.motor.build()

    def build_drive_command(self) -> Any:
        """The [drive] and [motor] tables as a :class:`mecanum.drive_sim.DriveCommand`
        (the compiled drive-train loop), or None for plain torques without a motor (the
        plain kernel integrates those exactly as scheduled)."""
        d = self.drive
        if d.mode == "torque" and self.motor is None:
            return None  # before the imports: the drive loop's kernels are not needed
        from .drive_modes import SpeedLoopGains
        from .drive_sim import DriveCommand

        motor = self.build_motor()
        times, values = d.knots()
        gains = None
        if d.kp_Nm_s_per_rad is not None and d.ki_Nm_per_rad is not None:
            gains = SpeedLoopGains(d.kp_Nm_s_per_rad, d.ki_Nm_per_rad, d.feedforward)
        elif d.mode != "torque":
            from .drive_modes import speed_loop_gains

            period = d.control_period_s or self.dt_s
            g = speed_loop_gains(self.build_vehicle(), period, d.bandwidth_rad_s)
            gains = SpeedLoopGains(g.kp_Nm_s_per_rad, g.ki_Nm_per_rad, d.feedforward)
        return DriveCommand(
            d.mode,
            times,
            values,
            motor=motor,
            control_period_s=d.control_period_s,
            gains=gains,
            max_wheel_speed_rad_s=d.max_wheel_speed_rad_s,
            feedforward=d.feedforward,
        )

    def build_drive(self) -> TorqueSchedule:
        """The torque input as a :class:`~mecanum.drive.TorqueSchedule` [N m] (torque mode;
        for the velocity modes see :meth:`build_drive_command`)."""
        if self.drive.mode != "torque":
            raise UserInputError(
                "drive.mode", self.drive.mode, "'torque' for a torque schedule", where="scenario"
            )
        if self.drive.schedule is not None:
            return TorqueSchedule(
                np.array([k.t_s for k in self.drive.schedule]),
                np.array([k.torques_Nm for k in self.drive.schedule]),
            )
        return TorqueSchedule.constant(np.array(self.drive.torques_Nm))

    def initial_state(self) -> np.ndarray:
        """(X, Y, psi, vx, vy, omega) in SI units."""
        i = self.initial
        return np.array([i.X_m, i.Y_m, math.radians(i.psi_deg), i.vx_m_s, i.vy_m_s, i.omega_rad_s])

    def model_options(self) -> dict[str, Any]:
        """Extra keyword arguments of the chosen model."""
        options = get_model(self.model).options
        return {name: getattr(self, field_) for name, field_ in options.items()}


#: The preset a [vehicle] table without preset or file takes its missing keys from.
DEFAULT_VEHICLE_PRESET = "paper-table-1"


def _used_keys(given: dict[str, Any]) -> set[str]:
    """The vehicle keys a build uses when ``given`` are given (the others are computed)."""
    used = {"mass_kg", "wheel_radius_m", "half_wheelbase_m", "half_track_m"}
    if "wheel_mass_kg" not in given:  # else J1 = m_w R^2 / 2 is computed
        used.add("wheel_spin_inertia_kgm2")
    if "mass_kg" not in given:
        used.add("wheel_load_N")
    if "yaw_inertia_kgm2" not in given:
        used |= {"body_length_m", "body_width_m", "wheel_mass_kg", "wheel_width_m"}
    return used


def build_vehicle(table: VehicleTable, base_dir: str | Path = ".") -> Vehicle:
    """Vehicle from a [vehicle] table (see :meth:`Scenario.build_vehicle`): the preset's or
    the vehicle file's values, overridden by the keys given. Without preset and file the
    keys used but not given come from :data:`DEFAULT_VEHICLE_PRESET` and are marked
    "inherited" in the provenance."""
    given = table.model_dump(exclude_none=True, exclude={"preset", "file"})
    source = "scenario file"
    preset = table.preset
    name = preset
    file_given: dict[str, Any] = {}
    if table.file is not None:
        path = Path(table.file)
        if not path.is_absolute():
            path = Path(base_dir) / path
        ftable, fname = read_vehicle_file(path)
        if ftable.file is not None:
            raise UserInputError("vehicle.file", table.file, "a vehicle file without a file key")
        file_given = ftable.model_dump(exclude_none=True, exclude={"preset", "file"})
        preset = ftable.preset
        name = fname
    base = {k: v for k, (v, _) in PAPER_TABLE_1.items()}
    prov = {k: why for k, (_, why) in PAPER_TABLE_1.items()}
    all_given = {**file_given, **given}
    for k in file_given:
        prov[k] = f"vehicle file {table.file}"
    for k in given:
        prov[k] = source
    p = {**base, **all_given}
    if preset is None:
        for k in _used_keys(all_given) - set(all_given):
            prov[k] = f"inherited from preset {DEFAULT_VEHICLE_PRESET} ({prov[k]})"
        # what make_vehicle computes or defaults to is not inherited: 45 deg rollers, the
        # spin inertia of the given wheel mass
        if "roller_angle_deg" not in all_given:
            p["roller_angle_deg"] = None
            prov.pop("roller_angle_deg", None)
        if "wheel_spin_inertia_kgm2" not in all_given and "wheel_mass_kg" in all_given:
            p["wheel_spin_inertia_kgm2"] = None
            prov.pop("wheel_spin_inertia_kgm2", None)
    if "wheel_load_N" not in all_given and "mass_kg" in all_given:
        p["wheel_load_N"] = p["mass_kg"] * G_STANDARD / 4.0
        prov["wheel_load_N"] = "computed: static m g / 4 from the given mass"
    if "yaw_inertia_kgm2" not in all_given:
        prov.pop("yaw_inertia_kgm2", None)
    label = name or DEFAULT_VEHICLE_PRESET
    if given or (name is None and all_given):
        label = f"{label} (modified)"
    return vehicle_from_table(p, prov, name=label)


def read_vehicle_file(path: str | Path) -> tuple[VehicleTable, str]:
    """A vehicle file's [vehicle] table and its ``name`` (default: the file's stem)."""
    from .io import read_text_input

    path = Path(path)
    text = read_text_input(path, "vehicle file")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise UserInputError("vehicle file", path.name, f"valid TOML ({e})") from None
    if "vehicle" not in data:
        raise UserInputError("[vehicle]", "missing", "a [vehicle] table", where=path.name)
    try:
        f = _VehicleFile.model_validate(data)
    except ValidationError as err:
        raise validation_to_user_error(err, path.name, _VehicleFile) from None
    name = f.name if f.name is not None else path.stem
    if not name.strip():
        raise UserInputError("name", name, "a text label", where=path.name)
    return f.vehicle, name


class _VehicleFile(_Table):
    """Schema of a vehicle file (for error messages)."""

    name: str | None = None
    vehicle: VehicleTable


def load_vehicle_file(path: str | Path) -> Vehicle:
    """A :class:`~mecanum.vehicle.Vehicle` from a vehicle file (TOML: ``name`` plus a
    [vehicle] table with the keys of a scenario's [vehicle] table; relative ``file`` keys
    are not allowed inside). Every mistake is one :class:`UserInputError`."""
    table, name = read_vehicle_file(path)
    if table.file is not None:
        raise UserInputError("vehicle.file", table.file, "no file key inside a vehicle file")
    v = build_vehicle(table, Path(path).parent)
    from dataclasses import replace

    return replace(v, name=name)


S = TypeVar("S", bound=Scenario)


def validation_to_user_error(
    err: ValidationError, where: str, schema: type[BaseModel]
) -> UserInputError:
    """The first pydantic error as a one-line :class:`UserInputError`."""
    e = err.errors()[0]
    loc = _location(e["loc"])
    value = e.get("input")
    if e["type"] == "extra_forbidden":
        model: Any = schema
        for part in e["loc"][:-1]:
            if isinstance(part, int):
                continue
            field = model.model_fields.get(part) if hasattr(model, "model_fields") else None
            ann = getattr(field, "annotation", None)
            inner = getattr(ann, "__args__", None)
            model = inner[0] if inner and hasattr(inner[0], "model_fields") else ann
        names = sorted(k for k in getattr(model, "model_fields", {}) if k != "base_dir")
        hint = ""
        if loc in ("reference", "controller") and "reference" not in names:
            hint = " (a tracking scenario? run it with `mecanum track`)"
        if isinstance(value, dict):
            value = _Shown(f"a table with keys {', '.join(map(str, value)) or '(none)'}")
        return UserInputError(loc, value, f"a known key: {', '.join(names)}{hint}", where=where)
    msg = e["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
    if e["type"] in ("float_type", "int_type", "string_type", "bool_type") and isinstance(
        value, (bool, str, int, float)
    ):
        kind = type(value).__name__.replace("str", "text").replace("bool", "true/false")
        msg = f"{msg} (this is {kind}; write a plain number, no quotes)"
        if e["type"] == "string_type":
            msg = e["msg"]
    if isinstance(value, dict):
        value = _Shown(f"a table with keys {', '.join(map(str, value)) or '(none)'}")
    return UserInputError(loc, value, msg[0].lower() + msg[1:], where=where)


class _Shown(str):
    """A value shown as written (no quotes) in a message."""

    def __repr__(self) -> str:
        return str(self)


def _location(loc: tuple) -> str:
    """A pydantic error location as the user wrote it: ``vehicle.mass_kg``,
    ``drive.schedule[2].t_s``; a whole table as ``[drive]``, the whole file as
    ``the file``."""
    parts: list[str] = []
    for x in loc:
        if isinstance(x, int):
            parts[-1:] = [f"{parts[-1] if parts else ''}[{x}]"]
        elif "[" in str(x) or "-" in str(x):  # a pydantic union tag (float | list[float])
            continue
        else:
            parts.append(str(x))
    return ".".join(parts) if parts else "the file"


def parse_scenario(
    data: dict[str, Any],
    schema: type[S] = Scenario,
    where: str = "scenario",
    base_dir: str | Path = ".",
) -> S:
    """Validate a scenario given as a dict (the parsed TOML)."""
    try:
        scenario = schema.model_validate({**data, "base_dir": str(base_dir)})
    except ValidationError as err:
        raise validation_to_user_error(err, where, schema) from None
    scenario.check_steps(where)
    return scenario


def load_scenario(path: str | Path, schema: type[S] = Scenario) -> S:
    """Read and validate a scenario TOML file; user errors become :class:`UserInputError`."""
    from .io import read_text_input

    path = Path(path)
    text = read_text_input(path, "SCENARIO")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise UserInputError("SCENARIO", path.name, f"valid TOML ({e})") from None
    if "base_dir" in data:
        raise UserInputError("base_dir", data["base_dir"], "no such key", where=path.name)
    # a sweep and a single run are one file: the [sweep] table is `mecanum sweep`'s, and a
    # single run of the same file runs the scenario as written (mecanum.sweeps validates it)
    data.pop("sweep", None)
    scenario = parse_scenario(data, schema, where=path.name, base_dir=path.parent)
    # Build once so that geometry errors (e.g. mass below the wheels' mass) surface here.
    scenario.build_vehicle()
    return scenario
