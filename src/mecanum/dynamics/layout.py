"""Packed parameter rows: one declaration per layout, offsets generated from named fields.

A compiled kernel reads its per-vehicle parameters from one flat float64 row (numba works
best with flat arrays and compile-time integer offsets). Each layout is declared once here
as an ordered list of named fields with their shapes; the offsets the kernels use are
generated from it, and everyone outside the kernels reads a row by name through
:class:`PackedRow` (``row.Jw`` -> the (4, 3) matrix), never by a hand-numbered offset.

The layout of the 6-state kernel (:mod:`.kernel`, :mod:`.kernel_blocked`) is
:data:`KERNEL_PARAMS`; a model with its own kernel declares its own :class:`Layout`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from math import prod
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Field:
    """One named block of a packed row: its shape (row-major), offset and meaning."""

    name: str
    shape: tuple[int, ...]
    offset: int
    doc: str

    @property
    def size(self) -> int:
        return prod(self.shape)

    @property
    def stop(self) -> int:
        return self.offset + self.size


class Layout:
    """An ordered set of named fields packed into one float64 row.

    ``Layout("name", [("B", (3, 4), "doc"), ("K", (), "doc"), ...])``: a shape ``()`` is a
    scalar. Offsets follow the declaration order.
    """

    def __init__(self, name: str, fields: Sequence[tuple[str, tuple[int, ...], str]]):
        self.name = name
        self._fields: dict[str, Field] = {}
        off = 0
        for fname, shape, doc in fields:
            if fname in self._fields:
                raise ValueError(f"layout {name}: field {fname!r} declared twice")
            f = Field(fname, tuple(shape), off, doc)
            self._fields[fname] = f
            off = f.stop
        self.size = off

    @property
    def fields(self) -> tuple[Field, ...]:
        return tuple(self._fields.values())

    def __contains__(self, name: str) -> bool:
        return name in self._fields

    def field(self, name: str) -> Field:
        try:
            return self._fields[name]
        except KeyError:
            raise KeyError(f"layout {self.name} has no field {name!r}") from None

    def offset(self, name: str) -> int:
        """Offset of a field in the row (for the kernels' compile-time constants)."""
        return self.field(name).offset

    def get(self, row: np.ndarray, name: str) -> np.ndarray | float:
        """Field ``name`` of a row: a float for a scalar, else a view of its shape."""
        f = self.field(name)
        if not f.shape:
            return float(row[f.offset])
        return row[f.offset : f.stop].reshape(f.shape)

    def empty(self) -> np.ndarray:
        """A zero row of this layout."""
        return np.zeros(self.size)

    def pack(self, values: dict[str, Any]) -> np.ndarray:
        """A row from ``{field: value}``; every field must be given (no silent zeros)."""
        missing = [n for n in self._fields if n not in values]
        extra = [n for n in values if n not in self._fields]
        if missing or extra:
            raise ValueError(f"layout {self.name}: missing {missing}, unknown {extra}")
        row = self.empty()
        for n, v in values.items():
            f = self._fields[n]
            row[f.offset : f.stop] = np.broadcast_to(np.asarray(v, dtype=float), f.shape).ravel()
        return row


class PackedRow:
    """A packed parameter row with named access: ``p.B`` (3, 4), ``p.v_eps`` (float).

    ``p.row`` is the raw array the kernels take (kept writeable, so that the compiled
    kernels see one array type; treat it as immutable).
    """

    __slots__ = ("layout", "row")

    def __init__(self, layout: Layout, row: np.ndarray):
        row = np.ascontiguousarray(row, dtype=np.float64)
        if row.shape != (layout.size,):
            raise ValueError(f"a {layout.name} row has {layout.size} values, got {row.shape}")
        object.__setattr__(self, "layout", layout)
        object.__setattr__(self, "row", row)

    def __getattr__(self, name: str):
        if name in ("layout", "row"):  # not yet set (unpickling)
            raise AttributeError(name)
        try:
            return self.layout.get(self.row, name)
        except KeyError:
            raise AttributeError(name) from None

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("PackedRow is immutable")

    def __reduce__(self):
        return (PackedRow, (self.layout, np.array(self.row)))

    def as_dict(self) -> dict[str, np.ndarray | float]:
        return {f.name: self.layout.get(self.row, f.name) for f in self.layout.fields}

    def __repr__(self) -> str:
        return f"PackedRow({self.layout.name}, {self.layout.size} values)"


#: The per-vehicle row of the 6-state kernel (models ``exact`` and ``paper``); see
#: :mod:`.kernel` for the equation these matrices enter. The blocked kernel's vector loop
#: reads only the fields before ``G`` (:data:`VECTOR_FIELDS`).
KERNEL_PARAMS = Layout(
    "kernel parameters",
    [
        ("B", (3, 4), "nu_dot per unit wheel torque [1/(kg m), 1/(kg m), 1/(kg m^2)]"),
        ("B_res", (3, 4), "nu_dot per unit resistance moment (same units as B)"),
        ("Jw", (4, 3), "wheel-rate Jacobian phi_dot = Jw nu [rad/m, rad/m, -]"),
        ("R", (4,), "wheel radii [m]"),
        ("P", (4,), "normal loads [N]"),
        ("x", (4,), "wheel x positions [m]"),
        ("y", (4,), "wheel y positions [m]"),
        ("c_x", (3,), "Coriolis coefficients on omega vy [-]"),
        ("c_y", (3,), "Coriolis coefficients on omega vx [-]"),
        ("a_ext", (3,), "external force as body acceleration [m/s^2, m/s^2, rad/s^2]"),
        ("K", (), "viscous rolling coefficient [s/m]"),
        ("F0", (), "Coulomb rolling coefficient [-]"),
        ("J1", (4,), "wheel spin inertias [kg m^2]"),
        ("cos_delta", (4,), "cos of the roller angles [-]"),
        ("s_sin_delta", (4,), "handedness times sin of the roller angles [-]"),
        ("JR", (4, 3), "rolling-speed Jacobian R_i Jw_i (derived, for speed) [-, -, m]"),
        ("PRK", (4,), "P_i R_i K (derived) [N m s/m]"),
        ("PRF0", (4,), "P_i R_i F0: breakaway moments (derived) [N m]"),
        ("JR_rank3", (), "1.0 if JR has rank 3 (all four wheels stuck means at rest)"),
        # ---- the stick-slip tables (read by the scalar kernel only) -----------------
        ("G", (4, 4), "G = JR B_res: rolling accelerations per unit resistance moment"),
        (
            "X_modes",
            (16, 4, 4),
            "per set S of stuck wheels (bit mask): pseudo-inverse of G restricted to S",
        ),
        (
            "N_modes",
            (16, 4),
            "per set S: unit null vector of G restricted to S if that null space is a line",
        ),
        (
            "P_modes",
            (16, 3, 3),
            "per set S: I - B_res X_S JR_S, the body acceleration with S held per unit free one",
        ),
        ("H_modes", (16, 4, 3), "per set S: X_S JR_S, holding moments per unit free acceleration"),
        ("simple_modes", (16,), "per set S: 1.0 if G restricted to S has full rank"),
    ],
)

#: Number of leading fields of :data:`KERNEL_PARAMS` the blocked kernel's vector loop reads.
VECTOR_FIELDS = KERNEL_PARAMS.offset("G")
