"""Registration of the model ``slip`` (:mod:`.slip`: wheel spin rates as states, floor
forces from the contact's slip) in :data:`mecanum.dynamics.MODELS`.

The model's own modules define its physics, kernel and parameter row; this module adapts
them to the registry's :class:`~.registry.Model` interface: the row's declaration as a
:class:`~.layout.Layout`, the per-wheel stuck flags of the kernel reduced to "held at rest"
per vehicle, the recorded outputs under the names every Trajectory uses.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..errors import UserInputError
from ..surface import Surface
from ..vehicle import Vehicle
from .layout import Layout, PackedRow
from .registry import Model, Prepared
from .slip_params import FIELDS, SLIP_STATE_NAMES

if TYPE_CHECKING:
    from . import slip

# The model's modules (.slip and its compiled .slip_kernel) are imported by the functions
# below when the model is first used: creating the compiled functions took ~30 ms of every
# process that imports mecanum, most of which never run this model.

#: The row of :func:`.slip.pack_slip`, declared as a :class:`Layout` (same order, so the
#: offsets equal :data:`.slip_params.OFFSETS`).
SLIP_PARAMS = Layout(
    "slip parameters",
    [(name, (n,) if n > 1 else (), f"{doc} [{unit}]") for name, n, unit, doc in FIELDS],
)


def _prepare(
    vehicle: Vehicle,
    surface: Surface,
    dt_s: float,
    slope_angle_rad: float = 0.0,
    losses: slip.RollerLosses | None = None,
    law: slip.SlipLaw | None = None,
) -> Prepared:
    from . import slip

    if slope_angle_rad:
        raise UserInputError(
            "slope_angle_rad", slope_angle_rad, "0 with model = 'slip' (no slope term yet)"
        )
    row = slip.pack_slip(vehicle, surface, dt_s, losses, law=law)
    return Prepared("slip", PackedRow(SLIP_PARAMS, row), vehicle, surface, dt_s, None)


def _run_batch(state0, t0, dt, n_steps, record_every, knot_t, knot_m, params):
    from . import slip

    states, stuck = slip.run_slip_batch(
        state0, t0, dt, n_steps, record_every, knot_t, knot_m, params
    )
    return states, np.all(stuck, axis=2)


def _reference(s0, t_eval, schedule, params, rtol, atol):
    from . import slip

    states = slip.reference_slip(s0, t_eval, schedule, params, rtol, atol)
    torques = schedule.at(t_eval)[0]
    return states, np.all(slip.slip_outputs(states, torques, params)["stuck"], axis=1)


def _initially_stuck(s0, torques0, params) -> bool:
    from .slip_kernel import WHEEL_TERMS, wheel_terms

    wt = np.empty((4, WHEEL_TERMS))
    # writeable copies (4 to 10 values): a read-only input would compile wheel_terms again
    wheel_terms(
        np.array(s0, dtype=float), np.array(torques0, dtype=float),
        np.ascontiguousarray(params, dtype=float), wt,
    )  # fmt: skip
    # held at rest: every wheel stuck and the body at rest
    return bool(np.all(wt[:, 8] > 0.5) and not np.any(s0[3:6]))


def _derived(states, torques, stuck, params, vehicle, surface) -> dict[str, np.ndarray]:
    from . import slip

    out = slip.slip_outputs(states, torques, params.row)
    out["wheel_rates"] = np.ascontiguousarray(states[:, 6:10])
    out["stuck_wheels"] = out.pop("stuck")
    return out


def _initial_state(vehicle: Vehicle, state6: np.ndarray) -> np.ndarray:
    """Pose and twist -> the model's state: the wheels roll without slip."""
    from . import slip

    return slip.initial_slip_state(vehicle, state6)


def _any_vehicle(vehicle: Vehicle) -> None:
    """The slip model describes any roller angle per wheel and any layout."""


#: The registered model ``slip`` (:data:`mecanum.dynamics.MODELS` ``["slip"]``); options
#: ``losses`` (:class:`.slip.RollerLosses`) and ``law`` (:class:`.slip.SlipLaw`).
MODEL = Model(
    name="slip",
    description="wheel spins as states, floor force from the contact slip, roller losses",
    state_names=tuple(SLIP_STATE_NAMES),
    layout=SLIP_PARAMS,
    prepare=_prepare,
    run_batch=_run_batch,
    reference=_reference,
    initially_stuck=_initially_stuck,
    derived=_derived,
    effective_mass_kg=lambda vehicle: vehicle.longitudinal_effective_mass_kg,
    check_vehicle=_any_vehicle,
    options={},
    step=None,
    form=None,
    no_slip=False,
    initial_state=_initial_state,
)
