"""The column names of every table the package writes, with their units, declared once.

Convention (the one ``summary.json`` and the coefficient names already use): a column is
the quantity's name followed by its SI unit as a suffix, ``/`` written ``_``, a power
written as a digit, products without a separator: ``t_s``, ``X_m``, ``vx_m_s``,
``omega_rad_s``, ``ax_m_s2``, ``M_1_Nm``, ``F_long_1_N``. A dimensionless quantity (a
ratio, a 0/1 flag, an index) has no suffix: ``adhesion_use_1``, ``stuck_1``. Per-wheel
quantities carry the wheel number 1..4 (1 FL, 2 FR, 3 RL, 4 RR) before the unit.

Readers of user files (drive logs, :func:`resolve_columns`) accept these names and, for
files written before this convention, the bare names (``t``, ``vx``, ``M_1``); a file that
gives one quantity under both names is refused.

``docs/units.md`` is this table (:func:`markdown_table`; a test keeps the two equal).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from .errors import UserInputError

#: Unit -> column suffix ("" for a dimensionless quantity).
UNIT_SUFFIX: dict[str, str] = {
    "": "",
    "s": "s",
    "m": "m",
    "rad": "rad",
    "m/s": "m_s",
    "rad/s": "rad_s",
    "m/s^2": "m_s2",
    "rad/s^2": "rad_s2",
    "N": "N",
    "N m": "Nm",
    "W": "W",
    "J": "J",
    "A": "A",
    "V": "V",
}

WHEELS = (1, 2, 3, 4)


@dataclass(frozen=True)
class Quantity:
    """One quantity of a table: its bare name (``base``; per wheel, the name before the
    wheel number), its SI unit ("" if dimensionless) and what it is."""

    base: str
    unit: str
    description: str
    per_wheel: bool = False

    @property
    def suffix(self) -> str:
        return UNIT_SUFFIX[self.unit]

    def name(self, wheel: int | None = None) -> str:
        """The column name, e.g. ``vx_m_s`` or (wheel 2) ``M_2_Nm``."""
        stem = self.bare(wheel)
        return f"{stem}_{self.suffix}" if self.suffix else stem

    def bare(self, wheel: int | None = None) -> str:
        """The name without unit (the names of files written before the convention)."""
        if self.per_wheel != (wheel is not None):
            raise ValueError(f"{self.base}: wheel number {'needed' if self.per_wheel else 'not'}")
        return f"{self.base}_{wheel}" if self.per_wheel else self.base

    def names(self) -> tuple[str, ...]:
        """The column names of all four wheels (or the one name)."""
        return tuple(self.name(i) for i in WHEELS) if self.per_wheel else (self.name(),)

    def display(self) -> str:
        """The name pattern as documented, e.g. ``M_i_Nm``."""
        stem = f"{self.base}_i" if self.per_wheel else self.base
        return f"{stem}_{self.suffix}" if self.suffix else stem


def _q(base: str, unit: str, description: str, per_wheel: bool = False) -> Quantity:
    if unit not in UNIT_SUFFIX:  # pragma: no cover - a declaration error
        raise ValueError(f"unit {unit!r} has no suffix")
    return Quantity(base, unit, description, per_wheel)


#: Every quantity a table of this package carries, in the order of ``trajectory.csv``
#: first, then the extra columns of tracking and validation tables.
QUANTITIES: tuple[Quantity, ...] = (
    _q("t", "s", "time"),
    _q("X", "m", "world position x of the centre of mass"),
    _q("Y", "m", "world position y of the centre of mass"),
    _q("psi", "rad", "heading (yaw) angle, counter-clockwise from world x"),
    _q("vx", "m/s", "body-frame velocity along the body x axis (forward)"),
    _q("vy", "m/s", "body-frame velocity along the body y axis (left)"),
    _q("omega", "rad/s", "yaw rate"),
    _q("phi_dot", "rad/s", "wheel spin rate (positive rolls the wheel forward)", True),
    _q("M", "N m", "wheel drive torque (positive rolls the wheel forward)", True),
    _q("ax", "m/s^2", "body-frame d(vx)/dt"),
    _q("ay", "m/s^2", "body-frame d(vy)/dt"),
    _q("alpha", "rad/s^2", "yaw acceleration d(omega)/dt"),
    _q("M_res", "N m", "rolling-resistance moment (the holding moment of a stuck wheel)", True),
    _q("F_long", "N", "floor force the wheel demands along its rolling direction", True),
    _q("F_lat", "N", "floor force the wheel demands across its rolling direction", True),
    _q("adhesion_use", "", "floor-force demand over the adhesion limit (> 1: slips)", True),
    _q("stuck", "", "1 if the vehicle is held at rest (all four wheels stuck), else 0"),
    _q("stuck", "", "1 if the wheel is stuck (held by its breakaway moment), else 0", True),
    _q("cross_track", "m", "signed distance to the reference path (left positive)"),
    _q("d_cross_track", "m/s", "rate of change of the cross-track error"),
    _q("heading_error", "rad", "heading minus the reference heading, wrapped to [-pi, pi)"),
    _q("arc_length", "m", "arc length of the closest reference point"),
    _q("X_ref", "m", "world x of the closest reference point"),
    _q("Y_ref", "m", "world y of the closest reference point"),
    _q("phi_dot_fit", "rad/s", "wheel spin rate of the fitted model (identify-log)", True),
    _q("current", "A", "motor current (drive.csv; inverse dynamics with a motor)", True),
    _q("voltage", "V", "motor terminal voltage (inverse dynamics with a motor)", True),
    _q("power", "W", "electrical power drawn by the motor", True),
    _q("saturated", "", "1 if the motor cannot deliver the torque at that speed, else 0", True),
    _q("phi_dot_cmd", "rad/s", "commanded wheel spin rate of a drive train (drive.csv)", True),
    _q("electrical_energy", "J", "electrical energy drawn by the four motors since t = 0"),
    _q("twist_scale", "", "factor a twist command was scaled by to keep wheels in limits"),
    _q("state_of_charge", "", "battery state of charge, 0..1"),
)


def quantity(base: str, per_wheel: bool | None = None) -> Quantity:
    """The declared :class:`Quantity` named ``base`` (``per_wheel`` picks between ``stuck``
    of the vehicle and ``stuck_i`` of a wheel)."""
    for q in QUANTITIES:
        if q.base == base and (per_wheel is None or q.per_wheel == per_wheel):
            return q
    raise KeyError(base)


def col(base: str, wheel: int | None = None) -> str:
    """The column name of quantity ``base`` (of wheel ``wheel`` 1..4 for a per-wheel one)."""
    return quantity(base, per_wheel=wheel is not None).name(wheel)


def wheel_cols(base: str) -> tuple[str, ...]:
    """The four column names of a per-wheel quantity, wheels 1..4."""
    return quantity(base, per_wheel=True).names()


# ---- the names every writer uses -----------------------------------------------------------
T = col("t")
X, Y, PSI = col("X"), col("Y"), col("psi")
VX, VY, OMEGA = col("vx"), col("vy"), col("omega")
POSE = (X, Y, PSI)
TWIST = (VX, VY, OMEGA)
ACCEL = (col("ax"), col("ay"), col("alpha"))
WHEEL_RATES = wheel_cols("phi_dot")
TORQUES = wheel_cols("M")
RESISTANCE = wheel_cols("M_res")
F_LONG = wheel_cols("F_long")
F_LAT = wheel_cols("F_lat")
ADHESION_USE = wheel_cols("adhesion_use")
STUCK = col("stuck")
STUCK_WHEELS = wheel_cols("stuck")
CROSS_TRACK = col("cross_track")
D_CROSS_TRACK = col("d_cross_track")
HEADING_ERROR = col("heading_error")
ARC_LENGTH = col("arc_length")
X_REF, Y_REF = col("X_ref"), col("Y_ref")
WHEEL_RATES_FIT = wheel_cols("phi_dot_fit")
CURRENTS = wheel_cols("current")
VOLTAGES = wheel_cols("voltage")
POWERS = wheel_cols("power")
SATURATED = wheel_cols("saturated")

#: The first columns of ``trajectory.csv``.
BASE_COLUMNS = [T, *POSE, *TWIST]

#: Every column of ``trajectory.csv`` in order (:meth:`mecanum.trajectory.Trajectory.
#: to_dataframe`).
TRAJECTORY_COLUMNS: tuple[str, ...] = (
    T,
    *POSE,
    *TWIST,
    *WHEEL_RATES,
    *TORQUES,
    *ACCEL,
    *RESISTANCE,
    *(c for pair in zip(F_LONG, F_LAT) for c in pair),
    *ADHESION_USE,
    STUCK,
    *STUCK_WHEELS,
)

#: Integer (0/1) columns of ``trajectory.csv``.
FLAG_COLUMNS = frozenset({STUCK, *STUCK_WHEELS})


def _all_pairs() -> dict[str, str]:
    """Column name -> bare name, for every declared column."""
    out: dict[str, str] = {}
    for q in QUANTITIES:
        for w in WHEELS if q.per_wheel else (None,):
            out[q.name(w)] = q.bare(w)
    return out


#: Bare name of each column (for readers of old files).
BARE_NAME: dict[str, str] = _all_pairs()


def resolve_columns(
    present: Iterable[str], wanted: Sequence[str], where: str = "<table>"
) -> dict[str, str]:
    """Which column of a user's table holds each ``wanted`` column (names of this module).

    Returns ``{wanted name: name in the file}`` for those present, under the suffixed name
    or the bare one (``vx_m_s`` or ``vx``); a wanted column absent under both is left out.
    A file that has both names of one quantity is an error (which one is meant?).
    """
    have = set(present)
    found: dict[str, str] = {}
    for name in wanted:
        bare = BARE_NAME.get(name, name)
        both = [n for n in dict.fromkeys((name, bare)) if n in have]
        if len(both) == 2:
            raise UserInputError(
                "columns",
                f"{name} and {bare}",
                f"one column for {bare} (the unit-suffixed name {name} or the bare name)",
                where=where,
            )
        if both:
            found[name] = both[0]
    return found


def markdown_table() -> str:
    """The convention as the Markdown table of ``docs/units.md``."""
    lines = ["| column | unit | quantity |", "|---|---|---|"]
    for q in QUANTITIES:
        unit = q.unit or "dimensionless (no suffix)"
        lines.append(f"| `{q.display()}` | {unit} | {q.description} |")
    return "\n".join(lines) + "\n"
