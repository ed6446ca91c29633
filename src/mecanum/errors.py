"""User-facing errors.

Every mistake a user can make (a bad config key, a negative mass, NaN in a data file, an
unknown fuzzy term) raises :class:`UserInputError`.  The CLI prints its one-line message and
exits with code 2; anything else that escapes is a bug and keeps its traceback.
"""

from __future__ import annotations

from typing import Any


class UserInputError(ValueError):
    """Bad input from the user: one line naming the field, the value and what is allowed."""

    def __init__(self, field: str, value: Any, allowed: str, *, where: str | None = None):
        self.field = field
        self.value = value
        self.allowed = allowed
        self.where = where
        prefix = f"{where}: " if where else ""
        super().__init__(f"{prefix}{field} = {value!r} is not allowed; expected {allowed}")


def require_finite(field: str, value: float) -> float:
    """Return ``value`` as float, or raise :class:`UserInputError` if it is not finite."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise UserInputError(field, value, "a finite number") from None
    if x != x or x in (float("inf"), float("-inf")):
        raise UserInputError(field, value, "a finite number")
    return x


def require_positive(field: str, value: float) -> float:
    """Return ``value`` if finite and > 0, else raise :class:`UserInputError`."""
    x = require_finite(field, value)
    if x <= 0.0:
        raise UserInputError(field, value, "a finite number > 0")
    return x


def require_nonnegative(field: str, value: float) -> float:
    """Return ``value`` if finite and >= 0, else raise :class:`UserInputError`."""
    x = require_finite(field, value)
    if x < 0.0:
        raise UserInputError(field, value, "a finite number >= 0")
    return x
