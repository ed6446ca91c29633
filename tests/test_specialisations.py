"""Each compiled function of the dynamics is compiled once for the package's own calls.

A second specialisation (a literal argument, a read-only array, a literal inside a tuple)
doubles that function's compile time on a cold cache and, for the kernels, the first call
a user waits for. One process makes the calls of the common runs (exact, paper and slip
models; a schedule with knots; the derived signals and the validity check; the drive-train
modes with and without sparse recording; a batch through the blocked kernel) and every
dispatcher of mecanum.dynamics must end with at most one signature, except one that asks
for its argument's value (``numba.literally``: contact._lanes, one loop per number of stuck
wheels). On a cache that already holds the kernels, a callee loaded inside its caller shows
no signature: the test is strict where the cache is cold (a fresh CI clone)."""

from __future__ import annotations

import subprocess
import sys

_CALLS = """
import inspect, warnings, numba, numpy as np, pkgutil, importlib
import mecanum as mc
import mecanum.dynamics as D
from mecanum.drive_sim import DriveCommand, simulate_drive
warnings.simplefilter("ignore")
veh = mc.paper_table_1()
for model in ("exact", "paper", "slip"):
    tr = mc.simulate(veh, "concrete", [0.1] * 4, 0.3, model=model)
    tr.accel, tr.summary()
knots = mc.TorqueSchedule(
    np.array([0.0, 0.1, 0.1, 0.3]), np.array([[0.1] * 4, [0.1] * 4, [0.2] * 4, [0.0] * 4])
)
for model in ("exact", "slip"):
    mc.simulate(veh, "concrete", knots, 0.3, model=model).accel
motor = mc.Motor.from_stall(
    stall_torque_Nm=0.1, no_load_speed_rad_s=100.0, voltage_V=12.0, current_limit_A=2.0,
    gear_ratio=10.0, gear_efficiency=0.9,
)
for model in ("exact", "slip"):
    for mode, value in (("twist", [0.3, 0.1, 0.2]), ("torque", [0.1] * 4)):
        for every in (1, 3):
            cmd = DriveCommand.constant(mode, value, motor=motor)
            simulate_drive(veh, "concrete", cmd, 0.3, model=model, record_every=every)
mc.simulate_batch([veh] * 300, "concrete", [0.1] * 4, 0.1)
mc.simulate_batch([veh] * 300, "concrete", knots, 0.1)
twice = []
for m in pkgutil.iter_modules(D.__path__):
    mod = importlib.import_module("mecanum.dynamics." + m.name)
    for name, obj in vars(mod).items():
        if isinstance(obj, numba.core.registry.CPUDispatcher) and len(obj.signatures) > 1:
            # one that asks for a literal (numba.literally) is compiled per value by design
            if obj.py_func.__module__ == mod.__name__ and (
                "literally(" not in inspect.getsource(obj.py_func)
            ):
                twice.append(f"{m.name}.{name}: {obj.signatures}")
print(twice)
"""


def test_the_common_runs_compile_each_dynamics_function_once():
    out = subprocess.run(
        [sys.executable, "-c", _CALLS], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip().splitlines()[-1] == "[]", out
