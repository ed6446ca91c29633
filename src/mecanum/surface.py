"""Floor surfaces: rolling resistance f = K v + F0 and adhesion (immutable values).

The paper (section 2) measured these on concrete, wood, brick and stone/marble, but its
Tables 2, 4, 5 and 6 did not survive the text conversion. What survived:

* rolling friction ordering wood < brick/stone < concrete (section 2.3.4, after Table 6);
* adhesion ordering marble < wood < concrete, "about 0.4" on concrete (section 2.2.4);
* Table 3 pulling forces (N, longitudinal / lateral): concrete 5.42 / 6.2, wood 2.28 / 2.88,
  marble 1.98 / 2.54;
* a steady speed of 1.17 m/s under 0.1 N m per wheel, reached at about t = 20 s (section 3).

The presets below are calibrated from those statements and are marked *illustrative*: they
reproduce the statements, not measurements. Replace them with ``mecanum identify`` output
for real work (``mecanum simulate --surfaces surfaces.toml``).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import UserInputError, require_nonnegative, require_positive
from .registry import Registry


@dataclass(frozen=True)
class Surface:
    """A floor.

    Attributes:
        name: label.
        rolling_K_s_per_m: K in f = K v + F0 [s/m] (paper eq. 34).
        rolling_F0: F0 in f = K v + F0 [-] (paper eq. 34); also the breakaway ratio.
        adhesion_longitudinal: theta along the wheel's rolling direction [-] (eq. 29).
        adhesion_lateral: theta across it [-] (eq. 29, Table 3 "horizontally").
        provenance: where each number came from.
    """

    name: str
    rolling_K_s_per_m: float
    rolling_F0: float
    adhesion_longitudinal: float
    adhesion_lateral: float
    provenance: dict[str, str] = field(default_factory=dict, compare=False, hash=False)

    def __post_init__(self) -> None:
        # stored as the floats the checks return: a numpy scalar or 0-d array would make
        # the surface unhashable (the set-up caches per vehicle-floor pair) or an array
        for name, check in (
            ("rolling_K_s_per_m", require_nonnegative),
            ("rolling_F0", require_nonnegative),
            ("adhesion_longitudinal", require_positive),
            ("adhesion_lateral", require_positive),
        ):
            object.__setattr__(self, name, check(name, getattr(self, name)))

    def rolling_coefficient(self, speed_m_s: float) -> float:
        """f(v) = K |v| + F0 [-] (paper eq. 34/37)."""
        return self.rolling_K_s_per_m * abs(speed_m_s) + self.rolling_F0

    def describe(self) -> dict[str, Any]:
        """Parameters as a flat dict."""
        return {
            "name": self.name,
            "rolling_K_s_per_m": self.rolling_K_s_per_m,
            "rolling_F0": self.rolling_F0,
            "adhesion_longitudinal": self.adhesion_longitudinal,
            "adhesion_lateral": self.adhesion_lateral,
        }

    def _repr_html_(self) -> str:  # Jupyter's rich display (mecanum.display)
        from .display import html

        return html(self)


def calibrate_rolling_from_steady_speed(
    steady_speed_m_s: float,
    torque_Nm: float,
    wheel_load_N: float,
    wheel_radius_m: float,
    effective_mass_kg: float,
    settle_time_s: float,
    settle_fraction: float = 0.99,
) -> tuple[float, float]:
    """(K, F0) that give a steady speed and a settling time under equal wheel torques.

    Straight motion obeys (docs/design.md 3) m_eff v' = 4 (M - (K v + F0) P R) / R, so
    v* = (M / (P R) - F0) / K and tau = m_eff / (4 K P); ``settle_fraction`` of v* is
    reached at t = -tau ln(1 - fraction).
    """
    tau = settle_time_s / -math.log(1.0 - settle_fraction)
    k = effective_mass_kg / (4.0 * wheel_load_N * tau)
    f0 = torque_Nm / (wheel_load_N * wheel_radius_m) - k * steady_speed_m_s
    return k, f0


#: The surface presets: name -> :class:`Surface` (a registry: add a floor with
#: ``SURFACE_PRESETS.register("tiles", Surface(...))``, with its provenance per number).
SURFACE_PRESETS: Registry[Surface] = Registry("surface preset", "surface.preset")

#: Load of one wheel [N] (paper Table 1), the divisor that turns Table 3's forces into
#: coefficients: it reproduces the paper's "about 0.4 on concrete" (docs/design.md 3).
TABLE_3_WHEEL_LOAD_N = 16.17

#: Paper Table 3, average pulling force [N]: (longitudinal, lateral). No other floor has one.
TABLE_3_TRACTION_N = {
    "concrete": (5.42, 6.2),
    "wood": (2.28, 2.88),
    "marble": (1.98, 2.54),
}


def _table_3_adhesion(name: str) -> tuple[float, float, str]:
    """(longitudinal, lateral, provenance) of a floor that has a row in paper Table 3."""
    lon_n, lat_n = TABLE_3_TRACTION_N[name]
    g1 = TABLE_3_WHEEL_LOAD_N
    why = (
        f"paper Table 3 ({lon_n} N / {lat_n} N) divided by the load"
        " of one wheel, 16.17 N (assumption: the paper does not say which load)"
    )
    return lon_n / g1, lat_n / g1, why


def _paper_presets() -> list[Surface]:
    """The four floors of the paper, each number with where it comes from."""
    # Concrete rolling coefficients calibrated from section 3's statements: 1.17 m/s steady
    # under 0.1 N m per wheel, reached at t = 20 s (read as 99 %), for the Table 1 vehicle
    # (m_eff = 6.6 + 4 J1/R^2 = 7.4 kg with our J1).
    k_c, f0_c = calibrate_rolling_from_steady_speed(
        1.17, 0.1, TABLE_3_WHEEL_LOAD_N, 0.05, 7.4, 20.0, 0.99
    )
    why_c = (
        "illustrative: calibrated so that the paper's vehicle reaches 1.17 m/s under 0.1 N m"
        " per wheel (section 3) with 99 % at t = 20 s"
    )
    # Other floors: the paper states only the ordering wood < brick/stone < concrete
    # (section 2.3.4). Our illustrative values keep that ordering and stay below the
    # breakaway of 0.1 N m (F0 P R < 0.1 N m) so the paper's case moves on every floor.
    ordering = "illustrative: ordering of section 2.3.4 only (our numbers)"
    # Brick has no row in Table 3 and no place in the adhesion ordering of section 2.2.4.
    brick_adhesion = (
        0.30,
        0.34,
        "our choice, no source: the paper gives no adhesion for brick (Table 3 lists"
        " concrete, wood and marble only); the values lie between wood's and concrete's",
    )
    floors = [  # name, (K, F0, provenance of both), (lon, lat, provenance of both)
        ("concrete", (k_c, f0_c, why_c), _table_3_adhesion("concrete")),
        ("brick", (0.023, 0.080, ordering), brick_adhesion),
        ("marble", (0.022, 0.078, ordering), _table_3_adhesion("marble")),
        ("wood", (0.020, 0.070, ordering), _table_3_adhesion("wood")),
    ]
    return [
        Surface(
            name=name,
            rolling_K_s_per_m=k,
            rolling_F0=f0,
            adhesion_longitudinal=lon,
            adhesion_lateral=lat,
            provenance={"rolling": why_r, "adhesion": why_a},
        )
        for name, (k, f0, why_r), (lon, lat, why_a) in floors
    ]


for _s in _paper_presets():
    SURFACE_PRESETS.register(_s.name, _s)

SURFACE_FIELDS = ("rolling_K_s_per_m", "rolling_F0", "adhesion_longitudinal", "adhesion_lateral")


def surface_preset(name: str, library: dict[str, Surface] | None = None) -> Surface:
    """A surface by name, from ``library`` first (if given), then the presets."""
    if library and name in library:
        return library[name]
    try:
        return SURFACE_PRESETS[name]
    except KeyError:
        names = sorted(set(SURFACE_PRESETS) | set(library or {}))
        raise UserInputError("surface.preset", name, f"one of {names}") from None


def load_surface_library(path: str | Path) -> dict[str, Surface]:
    """Read a surface library TOML (as written by ``mecanum identify``).

    Format: one table per surface, ``[surfaces.NAME]`` with the four keys of
    :data:`SURFACE_FIELDS`; a missing key is taken from the preset of the same name if
    there is one. Optional ``provenance`` string per surface.
    """
    from .io import read_text_input  # one reader for every user file (BOM, UTF-16, ...)

    path = Path(path)
    try:
        data = tomllib.loads(read_text_input(path, "--surfaces"))
    except tomllib.TOMLDecodeError as e:
        raise UserInputError("--surfaces", str(path), f"valid TOML ({e})") from None
    tables = data.get("surfaces")
    if not isinstance(tables, dict) or not tables:
        raise UserInputError(f"{path.name}: surfaces", tables, "a [surfaces.NAME] table")
    lib: dict[str, Surface] = {}
    for name, tab in tables.items():
        if not isinstance(tab, dict):
            raise UserInputError(f"{path.name}: surfaces.{name}", tab, "a table")
        unknown = set(tab) - set(SURFACE_FIELDS) - {"provenance"}
        if unknown:
            key = sorted(unknown)[0]
            raise UserInputError(
                f"{path.name}: surfaces.{name}.{key}", tab[key], f"one of {SURFACE_FIELDS}"
            )
        base = SURFACE_PRESETS.get(name)
        vals: dict[str, float] = {}
        for k in SURFACE_FIELDS:
            if k in tab:
                v = tab[k]
                if isinstance(v, bool) or not isinstance(v, (int, float)):
                    raise UserInputError(f"{path.name}: surfaces.{name}.{k}", v, "a number")
                vals[k] = float(v)
            elif base is not None:
                vals[k] = getattr(base, k)
            else:
                raise UserInputError(f"{path.name}: surfaces.{name}.{k}", None, "a number")
        try:
            lib[name] = Surface(
                name=name,
                provenance={"all": str(tab.get("provenance", f"read from {path.name}"))},
                **vals,
            )
        except UserInputError as e:
            where = f"{path.name}: surfaces.{name}.{e.field}"
            raise UserInputError(where, e.value, e.allowed) from None
    return lib
