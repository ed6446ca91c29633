"""Controller settings derived from the vehicle, the floor and the path.

The paper's controller (section 4) was designed for one vehicle (Table 1, 6.6 kg, R = 0.05 m)
on concrete: base torque 0.1 N m per wheel, torque limits +-0.25 N m, universes +-0.01 m,
+-0.05 m/s, +-0.15 N m. Copied onto another vehicle these numbers can be meaningless: a
22 kg robot with breakaway torque F0 P R = 0.38 N m never moves under 0.1 N m. Here every
setting is computed from physical quantities of the vehicle and floor, with the dimensionless
ratios fixed at the values of the paper's case, so that the paper's numbers come out for the
paper's vehicle (within 0.5 %, checked by the tests) and scale with any other.

Quantities (SI, per wheel i; docs/design.md sections 2-3 for J and the effective masses):

* breakaway torque          T0_i   = F0 P_i R_i                         (paper eq. 34 at v = 0)
* cruise torque             Tc_i   = (F0 + K v_c) P_i R_i               (eq. 34 at v = v_c)
* adhesion-limited torque   Tadh_i = theta_lon P_i R_i                  (eq. 29)
* generalised mass          M = diag(m, m, I_C) + J^T diag(J1) J  ->  m_x, m_y, I_z
* levers                    b_y = |(J^T p_crab)_y|  [N / N m],  b_psi = |(J^T p_yaw)_psi|

Settings:

* base torque   = min(Tc_i, BASE_FRACTION x limit), raised to BREAKAWAY_MARGIN x T0_i (at
  most MAX_BASE_FRACTION x limit) on a floor whose adhesion is close to its breakaway;
  v_c = 1.17 m/s, the paper's steady speed under 0.1 N m (section 3; the concrete preset
  is calibrated on it, so Tc = 0.1 N m);
* torque limits = +-LIMIT_FRACTION x min_i Tadh_i (0.9225 x 0.271 = 0.25 N m for the paper's
  vehicle: the 0.25 N m used so far, just below adhesion);
* output universe +-(limit - max base): the room the base torque leaves (0.15 N m);
* error universe +-ACCURACY x min(path scale, 0.5 m): "much skew" is 2 % of the path's
  lateral size (the sinusoid's amplitude, a circle's radius, ...), the project's accuracy
  target for the Fig. 13 case (0.02 x 0.5 m = 0.01 m);
* d_error universe: the one that gives the lateral loop the damping ratio
  LATERAL_DAMPING = 0.64 of the paper-vehicle design (0.05 m/s there) at its natural frequency
  omega_y = sqrt(k_p b_y / m_y), k_p the fuzzy surface's slope at the origin;
* heading term: k_psi = I_z w^2 / b_psi, k_omega = 2 zeta w I_z / b_psi, w = 6 rad/s,
  zeta = 0.8 (0.74 N m/rad and 0.20 N m s/rad for the paper's vehicle);
* PID: kp = the fuzzy slope (equal stiffness), kd and ki at the dimensionless values of the
  PID tuned on the paper's case (zeta_pid = 0.265, ki / (kp omega_y) = 0.273), u_max = the
  output universe, integral limit a third of it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from ..errors import UserInputError
from ..kinematics import jacobian
from ..surface import Surface
from ..vehicle import Vehicle
from .paper_controller import PATTERNS, PaperControllerDesign
from .pid import PIDGains

#: Steady speed of the paper's vehicle under the base torque 0.1 N m per wheel [m/s]
#: (paper section 3: 1.17 m/s on concrete); the cruise speed the base torque is sized for.
CRUISE_SPEED_M_S = 1.17
#: Torque limit as a share of the adhesion-limited torque (our choice: the 0.25 N m of the
#: paper-vehicle design over its theta N R = 0.271 N m on concrete, an 8 % margin).
LIMIT_FRACTION = 0.9225
#: Largest base torque as a share of the limit (our choice: a little above the paper's case,
#: 0.1 / 0.25, so that it is not capped, and the corrections keep >= 55 % of the limit).
BASE_FRACTION = 0.45
#: Base torque at least this multiple of the breakaway torque (our choice: steady speed
#: 0.15 F0 / K, ~0.5 m/s on the illustrative floors) and at most MAX_BASE_FRACTION of the
#: limit (our choice), when the cruise torque is capped by a low adhesion.
BREAKAWAY_MARGIN = 1.15
MAX_BASE_FRACTION = 0.8
#: "Much skew" as a share of the path's lateral size (our choice: the 2 % accuracy target of
#: the Fig. 13 case, error universe 0.01 m for its 0.5 m amplitude).
ACCURACY = 0.02
#: Path scale used at most [m] (our choice: the Fig. 13 amplitude; a larger path keeps the
#: 1 cm universe, the accuracy being asked in metres, not in shares of a large path).
MAX_PATH_SCALE_M = 0.5
#: Path scale of a straight line, which has no lateral size [m] (our choice: as Fig. 13).
LINE_PATH_SCALE_M = 0.5
#: Damping ratio of the small-signal lateral loop of the paper-vehicle fuzzy design
#: (k_d b_y / (2 m_y omega_y) with its slopes 14.6 N m/m, 1.48 N m s/m: 0.64).
LATERAL_DAMPING = 0.64
#: Inner heading loop: natural frequency [rad/s] and damping (our choice, docs/controller.md).
HEADING_OMEGA_RAD_S = 6.0
HEADING_DAMPING = 0.8
#: PID at the dimensionless values of the gains tuned on the paper's case (kp 14.6 N m/m,
#: kd 0.615 N m s/m, ki 50 N m/(m s); docs/controller.md): damping kd b_y / (2 m_y omega_y)
#: and ki / (kp omega_y).
PID_DAMPING = 0.265
PID_INTEGRAL_RATIO = 0.273
PID_INTEGRAL_LIMIT_FRACTION = 1.0 / 3.0


@dataclass(frozen=True)
class VehicleScales:
    """Physical scales of a vehicle on a floor that the controller settings derive from (SI).

    Attributes:
        breakaway_torque_Nm: F0 P_i R_i per wheel (4,) [N m].
        cruise_torque_Nm: (F0 + K v_c) P_i R_i per wheel (4,) [N m].
        adhesion_torque_Nm: theta_lon P_i R_i per wheel (4,) [N m].
        mass_forward_kg, mass_lateral_kg: diagonal of the generalised mass [kg].
        yaw_inertia_kgm2: its yaw entry (body plus spinning wheels) [kg m^2].
        crab_lever_per_m: lateral force per N m of the crab pattern [1/m].
        yaw_lever_per_m: yaw moment per N m of the yaw pattern [-] (N m / N m).
        cruise_speed_m_s: v_c [m/s]; open_loop_speed_m_s: steady speed under the cruise
            torque (eq. 34 solved for v; 0 if below breakaway) [m/s].
        time_constant_s: m_x / (K m g), the speed's time constant on the floor [s].
    """

    breakaway_torque_Nm: tuple[float, ...]
    cruise_torque_Nm: tuple[float, ...]
    adhesion_torque_Nm: tuple[float, ...]
    mass_forward_kg: float
    mass_lateral_kg: float
    yaw_inertia_kgm2: float
    crab_lever_per_m: float
    yaw_lever_per_m: float
    cruise_speed_m_s: float
    time_constant_s: float

    def as_dict(self) -> dict[str, Any]:
        """Plain dict (for JSON)."""
        return asdict(self)


def vehicle_scales(
    vehicle: Vehicle, surface: Surface, cruise_speed_m_s: float = CRUISE_SPEED_M_S
) -> VehicleScales:
    """The scales of :class:`VehicleScales` (formulas in the module docstring)."""
    if not (cruise_speed_m_s > 0 and math.isfinite(cruise_speed_m_s)):
        raise UserInputError("cruise_speed_m_s", cruise_speed_m_s, "a number > 0 [m/s]")
    pr = vehicle.loads_N * vehicle.radii_m
    j = jacobian(vehicle)
    gm = np.diag([vehicle.mass_kg, vehicle.mass_kg, vehicle.yaw_inertia_kgm2])
    gm = gm + j.T @ np.diag(vehicle.spin_inertias_kgm2) @ j
    crab = j.T @ np.array(PATTERNS["crab"])
    yaw = j.T @ np.array(PATTERNS["yaw"])
    k = surface.rolling_K_s_per_m
    weight = float(np.sum(vehicle.loads_N))
    return VehicleScales(
        breakaway_torque_Nm=tuple(float(x) for x in surface.rolling_F0 * pr),
        cruise_torque_Nm=tuple(float(x) for x in (surface.rolling_F0 + k * cruise_speed_m_s) * pr),
        adhesion_torque_Nm=tuple(float(x) for x in surface.adhesion_longitudinal * pr),
        mass_forward_kg=float(gm[0, 0]),
        mass_lateral_kg=float(gm[1, 1]),
        yaw_inertia_kgm2=float(gm[2, 2]),
        crab_lever_per_m=float(abs(crab[1])),
        yaw_lever_per_m=float(abs(yaw[2])),
        cruise_speed_m_s=float(cruise_speed_m_s),
        time_constant_s=float(gm[0, 0] / (k * weight)) if k > 0 else math.inf,
    )


def open_loop_speed(vehicle: Vehicle, surface: Surface, base_torques_Nm) -> float:
    """Steady straight-line speed under the base torques [m/s] (paper eq. 34 solved for v:
    sum M_i / R_i = sum (K v + F0) P_i); 0 below breakaway, inf without viscous part."""
    drive = float(np.sum(np.asarray(base_torques_Nm, dtype=float) / vehicle.radii_m))
    weight = float(np.sum(vehicle.loads_N))
    excess = drive - surface.rolling_F0 * weight
    if excess <= 0:
        return 0.0
    k = surface.rolling_K_s_per_m
    return excess / (k * weight) if k > 0 else math.inf


def path_scale_m(path: Any) -> float:
    """The lateral size of a reference path [m] that sets the error universe: a sinusoid's
    amplitude, a circle's radius, a figure-eight's half-height, half the smaller side of a
    waypoint path's bounding box; :data:`LINE_PATH_SCALE_M` for a straight line (or a
    sinusoid of amplitude 0). At most :data:`MAX_PATH_SCALE_M`."""
    if path is None:
        return MAX_PATH_SCALE_M
    p = path.params
    kind = path.kind
    if kind == "sinusoid":
        size = p.get("amplitude_m", 0.0)
    elif kind == "circle":
        size = p.get("radius_m", 0.0)
    elif kind == "figure_eight":
        size = min(p.get("half_width_m", 0.0), p.get("half_height_m", 0.0))
    elif kind == "line":
        size = 0.0
    else:
        x, y = path.x, path.y
        size = 0.5 * min(float(np.ptp(x)), float(np.ptp(y)))
    if not size > 0:
        size = LINE_PATH_SCALE_M
    return float(min(size, MAX_PATH_SCALE_M))


@lru_cache(maxsize=8)
def _unit_slopes(defuzz: str = "centroid") -> tuple[float, float]:
    """Small-signal slopes of the default design with unit universes (the shape constants
    c_p, c_d: slope = c u_range / input_range)."""
    sysm = PaperControllerDesign(
        error_universe_m=(-1.0, 1.0),
        d_error_universe_m_s=(-1.0, 1.0),
        output_universe_Nm=(-1.0, 1.0),
        defuzz=defuzz,
    ).system()
    return slopes_at_origin(sysm)


def slopes_at_origin(system, e_step: float | None = None, de_step: float | None = None):
    """Small-signal slopes of output ``d_FL`` of a two-input fuzzy system at the origin:
    (d u / d e [N m / m], d u / d de [N m s / m]), by central differences (1 % of each input
    universe's half-width, our choice)."""
    ev = system.evaluator()
    e_var, de_var = system.inputs
    he = e_step or 0.01 * 0.5 * (e_var.hi - e_var.lo)
    hd = de_step or 0.01 * 0.5 * (de_var.hi - de_var.lo)

    def f(e: float, d: float) -> float:
        return float(ev.evaluate_array(np.array([e, d]))[0])

    return (f(he, 0.0) - f(-he, 0.0)) / (2 * he), (f(0.0, hd) - f(0.0, -hd)) / (2 * hd)


@dataclass(frozen=True)
class DerivedController:
    """The settings of :func:`derive_controller` (SI units), with the scales they came from.

    Attributes:
        base_torques_Nm, torque_limits_Nm: per wheel [N m].
        error_universe_m, d_error_universe_m_s, output_universe_Nm: fuzzy universes.
        k_heading_Nm_per_rad, k_yaw_rate_Nm_s_per_rad: inner heading term.
        pid: the PID gains. path_scale_m: the path's lateral size used [m].
        lateral_omega_rad_s: small-signal lateral natural frequency [rad/s].
        scales: the :class:`VehicleScales`. notes: warnings (e.g. base torque capped).
    """

    base_torques_Nm: tuple[float, float, float, float]
    torque_limits_Nm: tuple[float, float]
    error_universe_m: tuple[float, float]
    d_error_universe_m_s: tuple[float, float]
    output_universe_Nm: tuple[float, float]
    k_heading_Nm_per_rad: float
    k_yaw_rate_Nm_s_per_rad: float
    pid: PIDGains
    path_scale_m: float
    lateral_omega_rad_s: float
    scales: VehicleScales
    notes: tuple[str, ...] = ()

    def design(self, **overrides: Any) -> PaperControllerDesign:
        """The fuzzy design with these universes (``overrides`` replace fields)."""
        kw: dict[str, Any] = dict(
            error_universe_m=self.error_universe_m,
            d_error_universe_m_s=self.d_error_universe_m_s,
            output_universe_Nm=self.output_universe_Nm,
        )
        kw.update(overrides)
        return PaperControllerDesign(**kw)

    def as_dict(self) -> dict[str, Any]:
        """Plain dict (for JSON)."""
        d = asdict(self)
        d["pid"] = dict(vars(self.pid))
        return d


def derive_controller(
    vehicle: Vehicle,
    surface: Surface,
    path: Any = None,
    *,
    cruise_speed_m_s: float = CRUISE_SPEED_M_S,
    defuzz: str = "centroid",
) -> DerivedController:
    """Controller settings for ``vehicle`` on ``surface`` following ``path`` (a
    :class:`~mecanum.control.trajectories.ReferencePath` or None); formulas and the numbers
    they give for the paper's vehicle in the module docstring."""
    sc = vehicle_scales(vehicle, surface, cruise_speed_m_s)
    notes: list[str] = []
    t_lim = LIMIT_FRACTION * min(sc.adhesion_torque_Nm)
    base_cap = BASE_FRACTION * t_lim
    base = [min(t, base_cap) for t in sc.cruise_torque_Nm]
    if any(t > base_cap for t in sc.cruise_torque_Nm):
        notes.append(
            f"base torque capped at {base_cap:.4g} N m ({BASE_FRACTION:g} x the torque limit) "
            f"below the cruise torque {max(sc.cruise_torque_Nm):.4g} N m: the floor's adhesion "
            f"does not allow {cruise_speed_m_s:g} m/s with room for corrections"
        )
    floor_ = [
        min(BREAKAWAY_MARGIN * t0, MAX_BASE_FRACTION * t_lim) for t0 in sc.breakaway_torque_Nm
    ]
    if any(b < f for b, f in zip(base, floor_)):
        base = [max(b, f) for b, f in zip(base, floor_)]
        notes.append(
            f"base torque raised to {max(base):.4g} N m, {BREAKAWAY_MARGIN:g} x the breakaway "
            f"torque F0 P R (at most {MAX_BASE_FRACTION:g} x the limit): the corrections keep "
            f"only {t_lim - max(base):.3g} N m on this floor"
        )
    if any(b <= t0 for b, t0 in zip(base, sc.breakaway_torque_Nm)):
        notes.append(
            f"base torque {max(base):.4g} N m does not exceed the breakaway torque "
            f"{max(sc.breakaway_torque_Nm):.4g} N m (F0 P R) within the adhesion limit: "
            "the vehicle will not move"
        )
    u_r = t_lim - max(base)
    scale = path_scale_m(path)
    e_u = ACCURACY * scale
    c_p, c_d = _unit_slopes(defuzz)
    kp = c_p * u_r / e_u
    b_y, m_y = sc.crab_lever_per_m, sc.mass_lateral_kg
    omega = math.sqrt(kp * b_y / m_y)
    # k_d = 2 zeta m_y omega / b_y = c_d u_r / de_u  ->  de_u
    de_u = c_d * u_r * b_y / (2.0 * LATERAL_DAMPING * m_y * omega)
    w, z = HEADING_OMEGA_RAD_S, HEADING_DAMPING
    i_z, b_psi = sc.yaw_inertia_kgm2, sc.yaw_lever_per_m
    pid = PIDGains(
        kp=float(kp),
        ki=float(PID_INTEGRAL_RATIO * kp * omega),
        kd=float(2.0 * PID_DAMPING * m_y * omega / b_y),
        u_max=float(u_r),
        i_limit=float(PID_INTEGRAL_LIMIT_FRACTION * u_r),
    )
    return DerivedController(
        base_torques_Nm=tuple(float(b) for b in base),  # type: ignore[arg-type]
        torque_limits_Nm=(-float(t_lim), float(t_lim)),
        error_universe_m=(-float(e_u), float(e_u)),
        d_error_universe_m_s=(-float(de_u), float(de_u)),
        output_universe_Nm=(-float(u_r), float(u_r)),
        k_heading_Nm_per_rad=float(i_z * w**2 / b_psi),
        k_yaw_rate_Nm_s_per_rad=float(2.0 * z * w * i_z / b_psi),
        pid=pid,
        path_scale_m=scale,
        lateral_omega_rad_s=float(omega),
        scales=sc,
        notes=tuple(notes),
    )
