"""Vehicle and wheel parameters (immutable values).

Conventions (docs/design.md section 1): body frame B at the centre of mass, x forward, y left,
z up. Wheels are numbered as in the paper: 1 front-left (+rho, +l), 2 front-right
(+rho, -l), 3 rear-left (-rho, +l), 4 rear-right (-rho, -l). The roller angle delta is the
angle between the roller axis and the wheel's rolling direction (45 deg: usual Mecanum
wheel, 0 deg: omni wheel). A user who measures the angle from the wheel *axle* (Gfrerrer
2008) passes ``90 - angle``. The roller axis of wheel i is (cos delta_i, s_i sin delta_i)
in B with handedness s = (-1, +1, +1, -1) (paper section 1.2, below eq. 7).
"""

from __future__ import annotations

import math
import operator
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .errors import UserInputError, require_finite, require_nonnegative, require_positive

#: Standard gravity [m/s^2]. The paper's Table 1 load (16.17 N per wheel for 6.6 kg on four
#: wheels) corresponds to g = 9.80 m/s^2; we keep the paper's load as given and use the
#: standard value wherever a load has to be computed from a mass.
G_STANDARD = 9.80665

#: Handedness s_i of wheels 1..4 (paper section 1.2: gamma_1 = gamma_4 = (cos, -sin),
#: gamma_2 = gamma_3 = (cos, sin)): the "O" layout that can turn on the spot.
HANDEDNESS = (-1, +1, +1, -1)

#: Largest roller angle we accept [rad]. At 90 deg the roller axis is the wheel axle and the
#: wheel cannot push the vehicle at all; tan(delta) diverges. Our choice: 89 deg.
MAX_ROLLER_ANGLE_RAD = math.radians(89.0)

WHEEL_NAMES = ("front-left", "front-right", "rear-left", "rear-right")


@dataclass(frozen=True)
class Wheel:
    """One Mecanum wheel.

    Attributes:
        x_m, y_m: wheel centre in the body frame [m].
        radius_m: rolling radius R [m].
        spin_inertia_kgm2: J1, inertia about the axle [kg m^2] (paper eq. 14).
        roller_angle_rad: delta, roller axis vs rolling direction [rad], 0 <= delta < 89 deg.
        handedness: s_i = +1 or -1 (roller axis (cos delta, s sin delta) in B).
        load_N: normal load on the floor [N] (paper Table 1 "load on each wheel").
    """

    x_m: float
    y_m: float
    radius_m: float
    spin_inertia_kgm2: float
    roller_angle_rad: float
    handedness: int
    load_N: float

    def __post_init__(self) -> None:
        require_finite("wheel x_m", self.x_m)
        require_finite("wheel y_m", self.y_m)
        require_positive("wheel_radius_m", self.radius_m)
        require_nonnegative("wheel_spin_inertia_kgm2", self.spin_inertia_kgm2)
        d = require_finite("roller_angle", self.roller_angle_rad)
        if not (0.0 <= d <= MAX_ROLLER_ANGLE_RAD):
            raise UserInputError(
                "roller_angle_deg", round(math.degrees(d), 6), "0 <= angle <= 89 (degrees)"
            )
        if self.handedness not in (-1, 1):
            raise UserInputError("handedness", self.handedness, "+1 or -1")
        require_positive("wheel_load_N", self.load_N)

    @property
    def roller_angle_deg(self) -> float:
        """Roller angle in degrees (user boundary only)."""
        return math.degrees(self.roller_angle_rad)

    @property
    def roller_axis(self) -> np.ndarray:
        """Unit roller axis gamma_i in the body frame, (cos delta, s sin delta)."""
        d = self.roller_angle_rad
        return np.array([math.cos(d), self.handedness * math.sin(d)])


@dataclass(frozen=True)
class Vehicle:
    """A four-wheel Mecanum vehicle: rigid body plus four wheels.

    Attributes:
        wheels: the four wheels, in the paper's order (1 FL, 2 FR, 3 RL, 4 RR).
        mass_kg: total mass m (body + wheels) [kg] (paper Table 1: 6.6 kg).
        yaw_inertia_kgm2: I_C, yaw inertia about the centre of mass, wheels included
            [kg m^2] (paper eq. 14: J0 + 4 (J2 + m_w (rho^2 + l^2))).
        name: a label for plots and reports.
        provenance: where each number came from (field -> text).
    """

    wheels: tuple[Wheel, Wheel, Wheel, Wheel]
    mass_kg: float
    yaw_inertia_kgm2: float
    name: str = "vehicle"
    provenance: dict[str, str] = field(default_factory=dict, compare=False, hash=False)

    def __post_init__(self) -> None:
        if len(self.wheels) != 4:
            raise UserInputError("wheels", len(self.wheels), "exactly 4 wheels")
        require_positive("mass_kg", self.mass_kg)
        require_positive("yaw_inertia_kgm2", self.yaw_inertia_kgm2)

    # ---- array views (SI) -------------------------------------------------------------
    @property
    def positions_m(self) -> np.ndarray:
        """Wheel centres, shape (4, 2) [m]."""
        return np.array([[w.x_m, w.y_m] for w in self.wheels])

    @property
    def radii_m(self) -> np.ndarray:
        """Wheel radii, shape (4,) [m]."""
        return np.array([w.radius_m for w in self.wheels])

    @property
    def spin_inertias_kgm2(self) -> np.ndarray:
        """Wheel spin inertias J1, shape (4,) [kg m^2]."""
        return np.array([w.spin_inertia_kgm2 for w in self.wheels])

    @property
    def roller_angles_rad(self) -> np.ndarray:
        """Roller angles delta_i, shape (4,) [rad]."""
        return np.array([w.roller_angle_rad for w in self.wheels])

    @property
    def roller_angles_deg(self) -> np.ndarray:
        """Roller angles in degrees, shape (4,) (user boundary only)."""
        return np.degrees(self.roller_angles_rad)

    @property
    def handedness(self) -> np.ndarray:
        """Handedness s_i, shape (4,)."""
        return np.array([w.handedness for w in self.wheels], dtype=float)

    @property
    def loads_N(self) -> np.ndarray:
        """Normal loads P_i, shape (4,) [N]."""
        return np.array([w.load_N for w in self.wheels])

    @property
    def has_equal_roller_angles(self) -> bool:
        """True if the four roller angles are equal (to 1e-12 rad)."""
        a = self.roller_angles_rad
        return bool(np.ptp(a) <= 1e-12)

    @property
    def longitudinal_effective_mass_kg(self) -> float:
        """m + sum(J1_i / R_i^2) [kg]: the inertia of straight forward motion (docs/design.md 3)."""
        return float(self.mass_kg + np.sum(self.spin_inertias_kgm2 / self.radii_m**2))

    # ---- derived variants -------------------------------------------------------------
    def with_roller_angles(self, angles_rad: float | np.ndarray) -> Vehicle:
        """A copy with one roller angle for all wheels, or four (wheels 1..4) [rad]."""
        a = np.broadcast_to(np.asarray(angles_rad, dtype=float), (4,))
        wheels = tuple(replace(w, roller_angle_rad=float(ai)) for w, ai in zip(self.wheels, a))
        return replace(self, wheels=wheels)

    def with_loads(self, loads_N: float | np.ndarray) -> Vehicle:
        """A copy with new normal loads, one number or four [N]."""
        p = np.broadcast_to(np.asarray(loads_N, dtype=float), (4,))
        wheels = tuple(replace(w, load_N=float(pi)) for w, pi in zip(self.wheels, p))
        return replace(self, wheels=wheels)

    def describe(self) -> dict[str, Any]:
        """Parameters as a flat dict in SI units (plus degrees for the roller angles)."""
        w = self.wheels[0]
        return {
            "name": self.name,
            "mass_kg": self.mass_kg,
            "yaw_inertia_kgm2": self.yaw_inertia_kgm2,
            "wheel_radius_m": [x.radius_m for x in self.wheels],
            "wheel_spin_inertia_kgm2": [x.spin_inertia_kgm2 for x in self.wheels],
            "roller_angle_deg": [x.roller_angle_deg for x in self.wheels],
            "wheel_load_N": [x.load_N for x in self.wheels],
            "half_wheelbase_m": abs(w.x_m),
            "half_track_m": abs(w.y_m),
        }

    def _repr_html_(self) -> str:  # Jupyter's rich display (mecanum.display)
        from .display import html

        return html(self)


#: The wheel attributes :func:`stack_vehicles` gathers, in the order of its array's last axis.
_WHEEL_ATTRS = operator.attrgetter(
    "x_m", "y_m", "radius_m", "spin_inertia_kgm2", "roller_angle_rad", "handedness", "load_N"
)


@dataclass(frozen=True)
class VehicleArrays:
    """The parameters of N vehicles as stacked arrays (SI units), the same numbers as each
    vehicle's array views (:attr:`Vehicle.positions_m`, ...) with a leading axis N.

    Built by :func:`stack_vehicles` in one pass over the wheels: the batch set-up reads
    these instead of calling the per-vehicle properties (each builds a small array, which
    for 10,000 vehicles cost more than the arithmetic).
    """

    positions_m: np.ndarray  # (N, 4, 2)
    radii_m: np.ndarray  # (N, 4)
    spin_inertias_kgm2: np.ndarray  # (N, 4)
    roller_angles_rad: np.ndarray  # (N, 4)
    handedness: np.ndarray  # (N, 4), float
    loads_N: np.ndarray  # (N, 4)
    mass_kg: np.ndarray  # (N,)
    yaw_inertia_kgm2: np.ndarray  # (N,)

    def __len__(self) -> int:
        return self.mass_kg.shape[0]


def stack_vehicles(vehicles: Sequence[Vehicle] | VehicleArrays) -> VehicleArrays:
    """The :class:`VehicleArrays` of N vehicles (returned as is if already stacked)."""
    if isinstance(vehicles, VehicleArrays):
        return vehicles
    n = len(vehicles)
    w = np.array([_WHEEL_ATTRS(x) for v in vehicles for x in v.wheels], dtype=float)
    w = w.reshape(n, 4, 7)
    body = np.array([(v.mass_kg, v.yaw_inertia_kgm2) for v in vehicles], dtype=float)
    body = body.reshape(n, 2)
    return VehicleArrays(
        positions_m=w[:, :, 0:2],
        radii_m=w[:, :, 2],
        spin_inertias_kgm2=w[:, :, 3],
        roller_angles_rad=w[:, :, 4],
        handedness=w[:, :, 5],
        loads_N=w[:, :, 6],
        mass_kg=body[:, 0],
        yaw_inertia_kgm2=body[:, 1],
    )


def box_yaw_inertia(
    body_mass_kg: float,
    body_length_m: float,
    body_width_m: float,
    wheel_mass_kg: float,
    wheel_radius_m: float,
    wheel_width_m: float,
    half_wheelbase_m: float,
    half_track_m: float,
) -> float:
    """Yaw inertia about the centre of mass, wheels included [kg m^2] (paper eq. 14).

    I_C = J0 + 4 (J2 + m_w (rho^2 + l^2)), with J0 = m_b (a^2 + b^2) / 12 for a uniform box
    body of length a and width b, and J2 = m_w (3 R^2 + w^2) / 12 for a wheel taken as a
    uniform disc of radius R and width w about its own vertical diameter (our modelling
    choice: the paper gives eq. 14 but no J0 or J2).
    """
    j0 = body_mass_kg * (body_length_m**2 + body_width_m**2) / 12.0
    j2 = wheel_mass_kg * (3.0 * wheel_radius_m**2 + wheel_width_m**2) / 12.0
    return j0 + 4.0 * (j2 + wheel_mass_kg * (half_wheelbase_m**2 + half_track_m**2))


#: Default roller angle of :func:`make_vehicle` [deg]: the usual Mecanum wheel.
DEFAULT_ROLLER_ANGLE_DEG = 45.0


def make_vehicle(
    *,
    mass_kg: float,
    wheel_radius_m: float,
    half_wheelbase_m: float,
    half_track_m: float,
    body_length_m: float | None = None,
    body_width_m: float | None = None,
    wheel_mass_kg: float | None = None,
    wheel_width_m: float | None = None,
    roller_angle_deg: float | np.ndarray | None = None,
    roller_angle_rad: float | np.ndarray | None = None,
    yaw_inertia_kgm2: float | None = None,
    wheel_spin_inertia_kgm2: float | np.ndarray | None = None,
    wheel_load_N: float | np.ndarray | None = None,
    name: str = "vehicle",
    provenance: dict[str, str] | None = None,
) -> Vehicle:
    """A symmetric four-wheel vehicle in the paper's layout from its dimensions (SI units).

    Inertias are computed unless given:

    * yaw inertia I_C by paper eq. 14 from a uniform box body (``body_length_m`` x
      ``body_width_m``, mass ``mass_kg`` - 4 ``wheel_mass_kg``) and disc wheels of width
      ``wheel_width_m`` (:func:`box_yaw_inertia`);
    * spin inertia J1 = m_w R^2 / 2 of each wheel as a uniform disc (our choice).

    ``roller_angle_deg`` (default 45) or ``roller_angle_rad`` (not both), the spin inertias
    and the loads take one value or four (wheels 1..4). Without a load, the static m g / 4
    [N]. The vehicle's provenance says for every computed value how it was computed, and
    "given" (or the caller's text) for the others.
    """
    rho = require_positive("half_wheelbase_m", half_wheelbase_m)
    l_ = require_positive("half_track_m", half_track_m)
    require_positive("mass_kg", mass_kg)
    r = require_positive("wheel_radius_m", wheel_radius_m)
    prov = dict(provenance or {})
    for key, value in (
        ("mass_kg", mass_kg),
        ("wheel_radius_m", wheel_radius_m),
        ("half_wheelbase_m", half_wheelbase_m),
        ("half_track_m", half_track_m),
        ("body_length_m", body_length_m),
        ("body_width_m", body_width_m),
        ("wheel_mass_kg", wheel_mass_kg),
        ("wheel_width_m", wheel_width_m),
        ("yaw_inertia_kgm2", yaw_inertia_kgm2),
        ("wheel_spin_inertia_kgm2", wheel_spin_inertia_kgm2),
        ("wheel_load_N", wheel_load_N),
    ):
        if value is not None:
            prov.setdefault(key, "given")
    if roller_angle_deg is not None and roller_angle_rad is not None:
        raise UserInputError(
            "roller_angle_rad", roller_angle_rad, "not together with roller_angle_deg (give one)"
        )
    if roller_angle_rad is None:
        if roller_angle_deg is None:
            roller_angle_deg = DEFAULT_ROLLER_ANGLE_DEG
            prov.setdefault("roller_angle_deg", "default 45 deg (the usual Mecanum wheel)")
        else:
            prov.setdefault("roller_angle_deg", "given")
        roller_angle_rad = np.radians(np.asarray(roller_angle_deg, dtype=float))
    else:
        prov.setdefault("roller_angle_deg", "given (in radians)")
    if wheel_mass_kg is not None:
        require_nonnegative("wheel_mass_kg", wheel_mass_kg)
    if wheel_spin_inertia_kgm2 is None:
        if wheel_mass_kg is None:
            raise UserInputError(
                "wheel_spin_inertia_kgm2", None, "a value, or wheel_mass_kg to compute it"
            )
        wheel_spin_inertia_kgm2 = 0.5 * wheel_mass_kg * r**2
        prov["wheel_spin_inertia_kgm2"] = (
            f"computed: J1 = m_w R^2 / 2 = {wheel_spin_inertia_kgm2:.6g} kg m^2 (uniform disc "
            "of the wheel's mass and radius; our choice)"
        )
    if yaw_inertia_kgm2 is None:
        missing = [
            k
            for k, v in (
                ("body_length_m", body_length_m),
                ("body_width_m", body_width_m),
                ("wheel_mass_kg", wheel_mass_kg),
                ("wheel_width_m", wheel_width_m),
            )
            if v is None
        ]
        if missing:
            raise UserInputError(
                "yaw_inertia_kgm2", None, f"a value, or {', '.join(missing)} to compute it"
            )
        body = mass_kg - 4.0 * wheel_mass_kg  # type: ignore[operator]
        if body <= 0:
            raise UserInputError(
                "mass_kg",
                mass_kg,
                f"> 4 x wheel_mass_kg = {4 * wheel_mass_kg}",  # type: ignore[operator]
            )
        yaw_inertia_kgm2 = box_yaw_inertia(
            body,
            body_length_m,
            body_width_m,
            wheel_mass_kg,
            r,
            wheel_width_m,
            rho,
            l_,  # type: ignore[arg-type]
        )
        prov["yaw_inertia_kgm2"] = (
            f"computed: paper eq. 14 = {yaw_inertia_kgm2:.6g} kg m^2 with a box body of "
            f"{body:g} kg (total minus the wheels), {body_length_m:g} x {body_width_m:g} m, "
            "and disc wheels (J2 = m_w (3R^2 + w^2)/12): our modelling choice"
        )
    if wheel_load_N is None:
        wheel_load_N = mass_kg * G_STANDARD / 4.0
        prov.setdefault("wheel_load_N", "computed: static m g / 4")
    deltas = np.broadcast_to(np.asarray(roller_angle_rad, dtype=float), (4,))
    j1 = np.broadcast_to(np.asarray(wheel_spin_inertia_kgm2, dtype=float), (4,))
    loads = np.broadcast_to(np.asarray(wheel_load_N, dtype=float), (4,))
    pos = ((rho, l_), (rho, -l_), (-rho, l_), (-rho, -l_))
    wheels = tuple(
        Wheel(
            x_m=float(x),
            y_m=float(y),
            radius_m=float(r),
            spin_inertia_kgm2=float(j1[i]),
            roller_angle_rad=float(deltas[i]),
            handedness=HANDEDNESS[i],
            load_N=float(loads[i]),
        )
        for i, (x, y) in enumerate(pos)
    )
    return Vehicle(
        wheels=wheels,  # type: ignore[arg-type]
        mass_kg=float(mass_kg),
        yaw_inertia_kgm2=float(yaw_inertia_kgm2),
        name=name,
        provenance=prov,
    )


def computed_values(vehicle: Vehicle) -> list[str]:
    """The parameters of ``vehicle`` that were computed, not given (from its provenance)."""
    return sorted(k for k, v in vehicle.provenance.items() if v.startswith("computed"))


def inherited_keys(vehicle: Vehicle) -> list[str]:
    """The parameters ``vehicle`` took from a preset it did not name (from its provenance;
    a [vehicle] table without a preset that did not give every key)."""
    return sorted(k for k, v in vehicle.provenance.items() if v.startswith("inherited"))


# ---- the paper's vehicle ---------------------------------------------------------------
#: Numbers of the paper's experimental AGV (Table 1 and section 2.1.2) and our choices for
#: what it does not give. Every entry says where it comes from.
PAPER_TABLE_1: dict[str, tuple[float, str]] = {
    "mass_kg": (6.6, "paper Table 1 (vehicle mass m_s), taken as total incl. wheels"),
    "wheel_mass_kg": (0.4, "paper Table 1 (wheel mass m_i)"),
    "body_length_m": (0.8, "paper Table 1 (length)"),
    "body_width_m": (0.6, "paper Table 1 (width)"),
    "body_height_m": (0.3, "paper Table 1 (height)"),
    "wheel_load_N": (16.17, "paper Table 1 (load on each wheel; = 6.6 kg x 9.80 / 4)"),
    "wheel_radius_m": (0.05, "paper section 2.1.2 (wheel diameter 0.1 m)"),
    "wheel_width_m": (0.04, "paper section 2.1.2 (wheel width 0.04 m)"),
    "roller_count": (9, "paper section 2.1.2 (9 rollers)"),
    "roller_length_m": (0.05, "paper section 2.1.2 (roller length 0.05 m)"),
    "roller_angle_deg": (45.0, "paper section 2.1.2 (rollers at 45 deg)"),
    "half_wheelbase_m": (
        0.30,
        "our choice: the paper gives no wheelbase; axles 0.1 m inside the 0.8 m body ends",
    ),
    "half_track_m": (
        0.28,
        "our choice: the paper gives no track; wheel mid-planes 0.02 m (half a wheel width)"
        " inside the 0.6 m body sides",
    ),
    "wheel_spin_inertia_kgm2": (
        0.5 * 0.4 * 0.05**2,
        "our choice: J1 = m_w R^2 / 2 (uniform disc); the paper gives no J1",
    ),
}


#: Keys of a vehicle table (:func:`vehicle_from_table`, the scenario's [vehicle] table and
#: a vehicle file), SI units, angles in degrees.
VEHICLE_KEYS = (
    "mass_kg",
    "wheel_radius_m",
    "half_wheelbase_m",
    "half_track_m",
    "body_length_m",
    "body_width_m",
    "wheel_mass_kg",
    "wheel_width_m",
    "roller_angle_deg",
    "yaw_inertia_kgm2",
    "wheel_spin_inertia_kgm2",
    "wheel_load_N",
)


def vehicle_from_table(
    params: dict[str, Any], provenance: dict[str, str], name: str = "vehicle"
) -> Vehicle:
    """A vehicle from a flat parameter table with the keys of :data:`VEHICLE_KEYS` (others,
    such as the paper's roller count, are ignored): :func:`make_vehicle` with degrees.
    Absent inertias are computed (see there)."""
    p = {k: params.get(k) for k in VEHICLE_KEYS}
    for k in ("roller_angle_deg", "wheel_spin_inertia_kgm2", "wheel_load_N"):
        if p[k] is not None:
            p[k] = np.asarray(p[k], dtype=float)
    if p["yaw_inertia_kgm2"] is None and p["wheel_mass_kg"] is not None:
        body = p["mass_kg"] - 4.0 * p["wheel_mass_kg"]
        if body <= 0:
            raise UserInputError(
                "vehicle.mass_kg", p["mass_kg"], f"> 4 x wheel_mass_kg = {4 * p['wheel_mass_kg']}"
            )
    return make_vehicle(**p, name=name, provenance=provenance)


def paper_table_1(roller_angle_deg: float | np.ndarray = 45.0) -> Vehicle:
    """The paper's experimental AGV (Table 1, section 2.1.2) with our documented choices.

    Yaw inertia from eq. 14 with a 5.0 kg box body (6.6 kg minus four 0.4 kg wheels) and
    disc wheels (see :func:`box_yaw_inertia`): I_C = 0.687 kg m^2.
    """
    a = np.asarray(roller_angle_deg, dtype=object)
    if a.size not in (1, 4) or a.ndim > 1 or any(isinstance(x, bool) for x in a.ravel()):
        raise UserInputError(
            "roller_angle_deg", roller_angle_deg, "one angle or four (wheels 1..4), in degrees"
        )
    params = {k: v for k, (v, _) in PAPER_TABLE_1.items()}
    params["roller_angle_deg"] = roller_angle_deg
    prov = {k: why for k, (_, why) in PAPER_TABLE_1.items()}
    return vehicle_from_table(params, prov, name="paper-table-1")


VEHICLE_PRESETS = {"paper-table-1": paper_table_1}


def vehicle_preset(name: str) -> Vehicle:
    """A named vehicle preset (``paper-table-1``)."""
    try:
        return VEHICLE_PRESETS[name]()
    except KeyError:
        raise UserInputError("vehicle.preset", name, f"one of {sorted(VEHICLE_PRESETS)}") from None
