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
        """Torques at times t: shape (N, len(t), 4) (N = 1 for a shared schedule) [N m]."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        m = self.torques_Nm
        if self.times_s.size == 1:
            return np.broadcast_to(m[:, :1, :], (m.shape[0], t.size, 4)).copy()
        # right-continuous at repeated knots, as the kernel
        out = np.empty((m.shape[0], t.size, 4))
        for i in range(4):
            for k in range(m.shape[0]):
                out[k, :, i] = _interp_right(t, self.times_s, m[k, :, i])
        return out

    @property
    def batch_size(self) -> int:
        """1 for a shared schedule, else N."""
        return int(self.torques_Nm.shape[0])


def _interp_right(t: np.ndarray, tk: np.ndarray, yk: np.ndarray) -> np.ndarray:
    j = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, tk.size - 2)
    t0, t1 = tk[j], tk[j + 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        w = np.where(t1 > t0, (t - t0) / (t1 - t0), 1.0)
    w = np.clip(w, 0.0, 1.0)
    y = (1 - w) * yk[j] + w * yk[j + 1]
    y = np.where(t <= tk[0], yk[0], y)
    return np.where(t >= tk[-1], yk[-1], y)


def as_drive(drive: object) -> TorqueSchedule | Controller:
    """Normalise a user drive: array -> constant schedule; schedule and callables pass."""
    if isinstance(drive, TorqueSchedule) or callable(drive):
        return drive  # type: ignore[return-value]
    return TorqueSchedule.constant(np.asarray(drive, dtype=float))
