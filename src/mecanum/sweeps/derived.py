"""Extra derived outputs a sweep can carry beside the run's summary: ``[sweep] extra_outputs``.

A group is named in the ``[sweep]`` table (``extra_outputs = ["straight_closed_form"]``)
and adds its columns to every row. A group is a pure function of one case's scenario and
its trajectory, so it is computed where the case runs, as part of the chunk.

* ``straight_closed_form`` - the paper's straight run (section 3: equal torques from rest):
  ``wheel_torque_Nm`` M (the common torque of the four wheels), the closed-form steady speed
  ``v_star_closed_m_s`` v* = (|M| / (P R) - F0) / K (docs/design.md 3; 0 below the breakaway
  torque F0 P R; speeds are magnitudes, so a negative torque drives backwards at the v* of
  |M|), the time constant ``time_constant_closed_s`` tau = m_eff / (4 K P) with the model's
  effective mass, ``time_to_two_thirds_closed_s`` = tau ln 3, and
  ``time_to_two_thirds_v_star_s``, the time the run's speed takes to reach 2/3 of v*
  (linear interpolation between samples; NaN if it does not). All NaN for a case whose four
  torques differ or follow a schedule: the closed form is that of equal constant torques.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

#: Columns of the ``straight_closed_form`` group (SI units in the names).
STRAIGHT_CLOSED_FORM = (
    "wheel_torque_Nm",
    "v_star_closed_m_s",
    "time_constant_closed_s",
    "time_to_two_thirds_closed_s",
    "time_to_two_thirds_v_star_s",
)


def straight_closed_form(sc, traj) -> dict[str, float]:
    """The ``straight_closed_form`` columns of one case (module docstring)."""
    from ..dynamics.straight import steady_speed_m_s, time_constant_s, time_to_fraction_s
    from ..trajectory import time_to_fraction

    out = dict.fromkeys(STRAIGHT_CLOSED_FORM, math.nan)
    torques = sc.drive.torques_Nm
    if torques is None or len(set(torques)) != 1:
        return out
    m = float(torques[0])
    veh, surf = traj.vehicle, traj.surface
    vstar = steady_speed_m_s(veh, surf, abs(m))
    tau = time_constant_s(veh, surf, sc.model)
    speed = np.hypot(traj.vx, traj.vy)
    t23 = time_to_fraction(traj.t, speed, vstar, 2.0 / 3.0) if 0 < vstar < math.inf else None
    out.update(
        wheel_torque_Nm=m,
        v_star_closed_m_s=vstar,
        time_constant_closed_s=tau,
        time_to_two_thirds_closed_s=time_to_fraction_s(tau),
        time_to_two_thirds_v_star_s=math.nan if t23 is None else t23,
    )
    return out


#: name -> (columns, function(scenario, trajectory) -> {column: value}).
EXTRA_OUTPUTS: dict[str, tuple[tuple[str, ...], Callable[[Any, Any], dict[str, float]]]] = {
    "straight_closed_form": (STRAIGHT_CLOSED_FORM, straight_closed_form),
}


def extra_columns(names: tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """The columns of the groups ``names``, in order."""
    return tuple(c for n in names for c in EXTRA_OUTPUTS[n][0])


def extra_row(names: tuple[str, ...] | list[str], sc, traj) -> dict[str, float]:
    """The columns of the groups ``names`` for one case."""
    row: dict[str, float] = {}
    for n in names:
        row.update(EXTRA_OUTPUTS[n][1](sc, traj))
    return row
