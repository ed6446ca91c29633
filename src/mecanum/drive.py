"""Wheel-torque inputs: constant, piecewise-linear schedule, or a controller callable.

A drive is one of
* an array of four torques [N m] (constant), or (N, 4) for a batch;
* a :class:`TorqueSchedule` (piecewise linear in time, held outside its knots);
* a callable ``f(t, state) -> torques`` (t [s]; state (6,) or (N, 6) as
  (X, Y, psi, vx, vy, omega); returns (4,) or (N, 4) [N m]). It is sampled at the start of
  each control period and held (zero-order hold) for the period, like a digital controller.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from .errors import UserInputError

Controller = Callable[[float, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class TorqueSchedule:
    """Piecewise-linear wheel torques.

    Attributes:
        times_s: knot times, non-decreasing, shape (K,) [s]; a repeated time makes a step.
        torques_Nm: knot torques, shape (K, 4) or (N, K, 4) for a batch [N m].
    """

    times_s: np.ndarray
    torques_Nm: np.ndarray

    def __post_init__(self) -> None:
        t = np.asarray(self.times_s, dtype=float)
        m = np.asarray(self.torques_Nm, dtype=float)
        if t.ndim != 1 or t.size == 0:
            raise UserInputError("drive.schedule", t.tolist(), "at least one knot")
        if not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
            raise UserInputError("drive.schedule.t_s", t.tolist(), "finite, non-decreasing times")
        if m.ndim == 2:
            m = m[None]
        if m.ndim != 3 or m.shape[1:] != (t.size, 4):
            raise UserInputError(
                "drive.schedule.torques_Nm",
                list(m.shape),
                f"shape ({t.size}, 4) or (N, {t.size}, 4)",
            )
        if not np.all(np.isfinite(m)):
            raise UserInputError("drive.schedule.torques_Nm", "non-finite", "finite torques")
        object.__setattr__(self, "times_s", t)
        object.__setattr__(self, "torques_Nm", m)

    @classmethod
    def constant(cls, torques_Nm: Sequence[float] | np.ndarray) -> TorqueSchedule:
        """Constant torques, (4,) or (N, 4) [N m]."""
        m = np.asarray(torques_Nm, dtype=float)
        if m.shape[-1:] != (4,) or m.ndim > 2:
            raise UserInputError("torques_Nm", m.tolist(), "four torques (wheels 1..4)")
        return cls(np.zeros(1), m[..., None, :] if m.ndim == 2 else m[None, :])

    def at(self, t: np.ndarray | float) -> np.ndarray:
        """Torques at times t: shape (N, len(t), 4) (N = 1 for a shared schedule) [N m],
        right-continuous at a step, exactly as the integrator evaluates the schedule."""
        from .dynamics.kernel import schedule_values

        t = np.ascontiguousarray(np.atleast_1d(np.asarray(t, dtype=float)))
        out = np.empty((self.torques_Nm.shape[0], t.size, 4))
        schedule_values(t, self.times_s, np.ascontiguousarray(self.torques_Nm), out)
        return out

    @property
    def batch_size(self) -> int:
        """1 for a shared schedule, else N."""
        return int(self.torques_Nm.shape[0])


def as_drive(drive: object) -> TorqueSchedule | Controller:
    """Normalise a user drive: array -> constant schedule; schedule and callables pass."""
    if isinstance(drive, TorqueSchedule) or callable(drive):
        return drive  # type: ignore[return-value]
    return TorqueSchedule.constant(np.asarray(drive, dtype=float))
