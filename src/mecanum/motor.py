"""Drive train of one wheel: a permanent-magnet DC motor, a gearbox and an optional battery.

All quantities at the *wheel* unless the name says ``motor``. With gear ratio G (motor turns
per wheel turn) and gear efficiency eta, the motor turns at w_m = G w and, in steady state
(the electrical time constant L/R is far below the mechanical ones; our modelling choice),

    i   = T_m / k_t                      current [A]
    u   = R i + k_e w_m                  terminal voltage [V]
    P_e = u i                            electrical power drawn [W] (negative: regeneration)
    P_cu = R i^2                         copper loss [W]

and the wheel torque is T = G eta T_m when the motor drives the wheel (T_m w_m >= 0) and
T = G T_m / eta when the wheel drives the motor (the gear loses power in both directions).

Limits (the H-bridge cannot exceed its supply, the driver its current limit):

    |u| <= U_supply,  |i| <= i_max   =>   T_m in [max(-k_t i_max, k_t (-U - k_e w_m) / R),
                                                  min(+k_t i_max, k_t (+U - k_e w_m) / R)]

In SI units the back-EMF constant k_e [V s/rad] equals the torque constant k_t [N m/A] for an
ideal motor; data sheets give both (k_e often as a speed constant in rpm/V), so both are kept.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import UserInputError, require_positive

#: rad/s per rpm.
RPM = 2.0 * math.pi / 60.0


@dataclass(frozen=True)
class Battery:
    """A battery: nominal voltage [V], capacity [A h]. Energy = voltage x capacity."""

    voltage_V: float
    capacity_Ah: float

    def __post_init__(self) -> None:
        require_positive("battery.voltage_V", self.voltage_V)
        require_positive("battery.capacity_Ah", self.capacity_Ah)

    @property
    def energy_J(self) -> float:
        """Stored energy when full [J] (3600 J per W h)."""
        return self.voltage_V * self.capacity_Ah * 3600.0


@dataclass(frozen=True)
class Motor:
    """One wheel's DC motor with gearbox (SI units; see the module docstring for the law).

    Build it from a data sheet with :meth:`from_stall` (stall torque and no-load speed at a
    supply voltage) or :meth:`from_constants` (torque constant, winding resistance, speed
    constant). ``current_limit_A`` is the driver's limit (inf: none).
    """

    torque_constant_Nm_per_A: float
    back_emf_V_s_per_rad: float
    resistance_ohm: float
    supply_voltage_V: float
    current_limit_A: float = math.inf
    gear_ratio: float = 1.0
    gear_efficiency: float = 1.0
    battery: Battery | None = None
    name: str = "motor"
    provenance: dict[str, str] = field(default_factory=dict, compare=False, hash=False)

    def __post_init__(self) -> None:
        require_positive("motor.torque_constant_Nm_per_A", self.torque_constant_Nm_per_A)
        require_positive("motor.back_emf_V_s_per_rad", self.back_emf_V_s_per_rad)
        require_positive("motor.resistance_ohm", self.resistance_ohm)
        require_positive("motor.supply_voltage_V", self.supply_voltage_V)
        if not (self.current_limit_A > 0):  # inf allowed
            raise UserInputError("motor.current_limit_A", self.current_limit_A, "a number > 0")
        require_positive("motor.gear_ratio", self.gear_ratio)
        eta = self.gear_efficiency
        if not (0.0 < eta <= 1.0):
            raise UserInputError("motor.gear_efficiency", eta, "a number in (0, 1]")

    # ---- constructors from data sheets ------------------------------------------------------
    @classmethod
    def from_stall(
        cls,
        *,
        stall_torque_Nm: float,
        no_load_speed_rad_s: float,
        voltage_V: float,
        current_limit_A: float = math.inf,
        gear_ratio: float = 1.0,
        gear_efficiency: float = 1.0,
        stall_current_A: float | None = None,
        battery: Battery | None = None,
        name: str = "motor",
    ) -> Motor:
        """Motor (shaft) stall torque [N m] and no-load speed [rad/s] at ``voltage_V``.

        k_e = U / w_0 and, from the stall point T_s = k_t U / R: R = k_t U / T_s. With the
        stall current, k_t = T_s / i_s and R = U / i_s; without it, k_t = k_e (ideal motor).
        """
        ts = require_positive("motor.stall_torque_Nm", stall_torque_Nm)
        w0 = require_positive("motor.no_load_speed_rad_s", no_load_speed_rad_s)
        u = require_positive("motor.voltage_V", voltage_V)
        ke = u / w0
        if stall_current_A is None:
            kt = ke
            r = kt * u / ts
            how = "k_t = k_e = U / w0 (ideal motor), R = k_t U / T_stall"
        else:
            i_s = require_positive("motor.stall_current_A", stall_current_A)
            kt = ts / i_s
            r = u / i_s
            how = "k_t = T_stall / i_stall, R = U / i_stall, k_e = U / w0"
        return cls(
            torque_constant_Nm_per_A=kt,
            back_emf_V_s_per_rad=ke,
            resistance_ohm=r,
            supply_voltage_V=u,
            current_limit_A=current_limit_A,
            gear_ratio=gear_ratio,
            gear_efficiency=gear_efficiency,
            battery=battery,
            name=name,
            provenance={"constants": f"from stall torque and no-load speed: {how}"},
        )

    @classmethod
    def from_constants(
        cls,
        *,
        torque_constant_Nm_per_A: float,
        resistance_ohm: float,
        voltage_V: float,
        speed_constant_rad_s_per_V: float | None = None,
        current_limit_A: float = math.inf,
        gear_ratio: float = 1.0,
        gear_efficiency: float = 1.0,
        battery: Battery | None = None,
        name: str = "motor",
    ) -> Motor:
        """Torque constant [N m/A], winding resistance [ohm], supply voltage [V] and the
        speed constant k_v [rad/s per V] (k_e = 1 / k_v; without it k_e = k_t)."""
        kt = require_positive("motor.torque_constant_Nm_per_A", torque_constant_Nm_per_A)
        if speed_constant_rad_s_per_V is None:
            ke = kt
        else:
            ke = 1.0 / require_positive(
                "motor.speed_constant_rad_s_per_V", speed_constant_rad_s_per_V
            )
        return cls(
            torque_constant_Nm_per_A=kt,
            back_emf_V_s_per_rad=ke,
            resistance_ohm=resistance_ohm,
            supply_voltage_V=voltage_V,
            current_limit_A=current_limit_A,
            gear_ratio=gear_ratio,
            gear_efficiency=gear_efficiency,
            battery=battery,
            name=name,
            provenance={"constants": "from torque constant, resistance and speed constant"},
        )

    # ---- derived data-sheet figures (at the wheel) -------------------------------------------
    @property
    def no_load_wheel_speed_rad_s(self) -> float:
        """Wheel speed at which the back-EMF equals the supply [rad/s]: U / (k_e G)."""
        return self.supply_voltage_V / (self.back_emf_V_s_per_rad * self.gear_ratio)

    @property
    def stall_wheel_torque_Nm(self) -> float:
        """Wheel torque at zero speed within the supply and current limits [N m]."""
        return float(self.torque_limits(0.0)[1])

    def describe(self) -> dict[str, float | str]:
        """Parameters and derived wheel-side figures, SI units."""
        return {
            "name": self.name,
            "torque_constant_Nm_per_A": self.torque_constant_Nm_per_A,
            "back_emf_V_s_per_rad": self.back_emf_V_s_per_rad,
            "resistance_ohm": self.resistance_ohm,
            "supply_voltage_V": self.supply_voltage_V,
            "current_limit_A": self.current_limit_A,
            "gear_ratio": self.gear_ratio,
            "gear_efficiency": self.gear_efficiency,
            "stall_wheel_torque_Nm": self.stall_wheel_torque_Nm,
            "no_load_wheel_speed_rad_s": self.no_load_wheel_speed_rad_s,
        }

    # ---- the law -----------------------------------------------------------------------------
    def motor_torque(self, wheel_torque_Nm, wheel_rate_rad_s) -> np.ndarray:
        """Motor shaft torque [N m] that gives ``wheel_torque_Nm`` at ``wheel_rate_rad_s``.

        Driving (power flows to the wheel, T w > 0, or at rest): T_m = T / (G eta);
        braking (T w < 0): T_m = T eta / G.
        """
        t = np.asarray(wheel_torque_Nm, dtype=float)
        w = np.asarray(wheel_rate_rad_s, dtype=float)
        g, eta = self.gear_ratio, self.gear_efficiency
        return np.where(t * w < 0.0, t * eta / g, t / (g * eta))

    def electrical(self, wheel_torque_Nm, wheel_rate_rad_s) -> dict[str, np.ndarray]:
        """Current [A], terminal voltage [V], electrical power [W] (negative: regenerated),
        copper loss [W] and gear loss [W] for wheel torques and rates (arrays broadcast)."""
        t = np.asarray(wheel_torque_Nm, dtype=float)
        w = np.asarray(wheel_rate_rad_s, dtype=float)
        tm = self.motor_torque(t, w)
        wm = self.gear_ratio * w
        i = tm / self.torque_constant_Nm_per_A
        u = self.resistance_ohm * i + self.back_emf_V_s_per_rad * wm
        p_shaft = tm * wm
        return {
            "current_A": i,
            "voltage_V": u,
            "power_W": u * i,
            "copper_loss_W": self.resistance_ohm * i * i,
            # the EMF power k_e w_m i equals the shaft power only for k_e = k_t; the rest of
            # the data-sheet mismatch is counted with the iron and friction losses we omit
            "gear_loss_W": p_shaft - t * w,
        }

    @property
    def limit_constants(self) -> tuple[float, float, float, float, float]:
        """The constants of :meth:`torque_limits`, multiplied out once so that the limits at
        a wheel rate w need no division (the compiled drive loop clips with the same ones):
        k_t i_max [N m], k_t U / R [N m] and k_t k_e G / R [N m s/rad] on the motor side
        (T_m <= k_t U / R - (k_t k_e G / R) w is the supply's limit k_t (U - k_e G w) / R),
        and the wheel torque per motor torque G eta (driving) and G / eta (braking)."""
        kt, ke, r = self.torque_constant_Nm_per_A, self.back_emf_V_s_per_rad, self.resistance_ohm
        g, eta = self.gear_ratio, self.gear_efficiency
        return (
            kt * self.current_limit_A,
            kt * self.supply_voltage_V / r,
            kt * ke * g / r,
            g * eta,
            g / eta,
        )

    def torque_limits(self, wheel_rate_rad_s) -> tuple[np.ndarray, np.ndarray]:
        """(lowest, highest) wheel torque [N m] the drive can give at a wheel rate [rad/s]:
        the supply and current limits on the motor side (module docstring), through the gear
        (driving quadrant: G eta T_m; braking quadrant: G T_m / eta), with the constants of
        :attr:`limit_constants`."""
        w = np.asarray(wheel_rate_rad_s, dtype=float)
        tmax, tu, tw, g_drive, g_brake = self.limit_constants
        drop = tw * w
        tm_hi = np.minimum(tmax, tu - drop)
        tm_lo = np.maximum(-tmax, -tu - drop)

        def to_wheel(tm):
            return tm * np.where(tm * w < 0.0, g_brake, g_drive)

        return to_wheel(tm_lo), to_wheel(tm_hi)

    def saturate(self, wheel_torque_Nm, wheel_rate_rad_s) -> tuple[np.ndarray, np.ndarray]:
        """Wheel torques clipped to :meth:`torque_limits`, and a flag per value that says
        whether the clip changed it."""
        t = np.asarray(wheel_torque_Nm, dtype=float)
        lo, hi = self.torque_limits(wheel_rate_rad_s)
        c = np.clip(t, lo, np.maximum(lo, hi))
        return c, c != t

    def _repr_html_(self) -> str:  # Jupyter's rich display (mecanum.display)
        from .display import html

        return html(self)


def battery_state_of_charge(
    battery: Battery, t_s: np.ndarray, power_W: np.ndarray, regenerate: bool = True
) -> np.ndarray:
    """State of charge (1 = full) along a run from the total electrical power drawn [W]
    (trapezoidal rule in time). Without regeneration, negative power charges nothing."""
    p = np.asarray(power_W, dtype=float)
    if not regenerate:
        p = np.maximum(p, 0.0)
    t = np.asarray(t_s, dtype=float)
    e = np.concatenate([[0.0], np.cumsum(0.5 * (p[1:] + p[:-1]) * np.diff(t))])
    return 1.0 - e / battery.energy_J
