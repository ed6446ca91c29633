"""The sizing scenario file (TOML) for ``mecanum size``: vehicle, floor, motor, duty cycle.

```toml
title = "22 kg AGV on concrete"

[vehicle]                      # as in every scenario (preset and overrides)
mass_kg = 22.0

[surface]
preset = "concrete"

[motor]                        # a data sheet: stall torque and no-load speed ...
stall_torque_Nm = 0.35
no_load_speed_rpm = 4000
voltage_V = 24.0
# ... or constants: torque_constant_Nm_per_A, resistance_ohm, speed_constant_rpm_per_V
current_limit_A = 6.0
gear_ratio = 10.0
gear_efficiency = 0.85
# battery_voltage_V = 24.0, battery_capacity_Ah = 10.0

[reference]                    # the path, as in tracking scenarios
type = "line"
length_m = 10.0

[duty]
speed_m_s = 1.0                # cruise speed
accel_m_s2 = 0.5               # acceleration and braking
heading = "fixed"              # or "tangent" (the body turns with the path)
payload_kg = 10.0
```

Speeds in rpm only at this boundary (data sheets give them so), in names that say so.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, ClassVar, Literal

from pydantic import Field, model_validator

from .config import MotorTable, Scenario, _Table, load_scenario
from .tracking.schema import ReferenceTable, reference_from_table

Pos = Annotated[float, Field(gt=0, allow_inf_nan=False, strict=True)]
NonNeg = Annotated[float, Field(ge=0, allow_inf_nan=False, strict=True)]

__all__ = ["DutyTable", "MotorTable", "SizingScenario", "load_sizing_scenario"]


class DutyTable(_Table):
    """[duty]: how the path is driven (rest to rest, trapezoidal speed profile)."""

    speed_m_s: Pos = 1.0
    accel_m_s2: Pos = 0.5
    heading: Literal["fixed", "tangent"] = "fixed"
    payload_kg: NonNeg = 0.0
    dt_s: Annotated[float, Field(gt=0, le=0.1, allow_inf_nan=False, strict=True)] = 0.01


class SizingScenario(Scenario):
    """A sizing scenario: vehicle and floor as in every scenario, plus ``[motor]``
    (optional: without it only torques, speeds and grip are reported), ``[reference]`` and
    ``[duty]``. The torques are the unknowns, so ``[drive]`` and ``[initial]`` are refused."""

    USES_MOTOR: ClassVar[bool] = True
    reference: ReferenceTable = ReferenceTable(type="line", length_m=10.0)
    duty: DutyTable = DutyTable()

    @model_validator(mode="after")
    def _no_drive(self) -> SizingScenario:
        for table in ("drive", "initial"):
            if table in self.model_fields_set:
                raise ValueError(f"[{table}] is not used by sizing (the torques are computed)")
        return self

    def build_reference(self):
        """The duty path (:func:`mecanum.tracking.schema.reference_from_table`)."""
        return reference_from_table(self.reference, self.base_dir)


def load_sizing_scenario(path: str | Path) -> SizingScenario:
    """Read and validate a sizing scenario; the motor and path are built once here so that
    every mistake surfaces before any output is written."""
    sc = load_scenario(path, SizingScenario)
    if sc.motor is not None:
        sc.motor.build()
    sc.build_reference()
    return sc
