"""The tracking law as a drive callable of :func:`mecanum.simulate.simulate` (the
``engine="simulate"`` path, checked against the compiled loop by the tests)."""

from __future__ import annotations

import numpy as np

from ..control import trajectories as tr
from .loop import control_step
from .spec import CONTROLLERS, TrackingController


class TrackingDrive:
    """The tracking law as a drive callable ``(t, state) -> torques`` for
    :func:`mecanum.simulate.simulate` (stateful: projection index, PID integral; call
    :meth:`reset` before reusing it for another run)."""

    def __init__(self, controller: TrackingController, path: tr.ReferencePath):
        self.controller = controller
        self.path = path
        self.system = controller.fuzzy_system()
        self.fa = self.system.compile()
        self.kind = CONTROLLERS[controller.kind].code
        self.cp = controller.param_vector()
        self.window = path.window_segments(controller.window_m)
        self.fws = np.empty(self.fa.ws_size)
        self.xin = np.empty(2)
        self.fout = np.empty(self.fa.n_out)
        self.proj = np.empty(tr.N_PROJ)
        self.counts = np.zeros(self.fa.n_in, dtype=np.int64)
        self.cstate = np.array([-1.0, 0.0])
        self.log: list[tuple[float, float, float]] = []

    def reset(self) -> None:
        """Forget the run's state (projection index, integral, clip counts, log)."""
        self.cstate[:] = (-1.0, 0.0)
        self.counts[:] = 0
        self.log.clear()

    def __call__(self, t: float, state: np.ndarray) -> np.ndarray:
        m = np.empty(4)
        s = np.ascontiguousarray(state, dtype=float)
        e, de = control_step(
            self.kind,
            self.fa,
            self.fws,
            self.counts,
            self.cp,
            self.path.table,
            self.path.closed,
            self.window,
            self.cstate,
            float(t),
            s,
            m,
            self.xin,
            self.fout,
            self.proj,
        )
        self.log.append((float(t), float(e), float(de)))
        return m
