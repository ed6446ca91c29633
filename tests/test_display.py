"""Rich displays (mecanum.display): every result's ``_repr_html_`` is well-formed XML, shows
its headline numbers (recomputed here from the object itself), highlights its warnings and
escapes every user string; ``repr`` is one line without arrays."""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET
from dataclasses import replace

import numpy as np
import pytest

import mecanum as mc
from mecanum import display
from mecanum.control import trajectories as T
from mecanum.identify.log_fit import LogFit
from mecanum.identify.result import Estimate
from mecanum.inverse import inverse_dynamics
from mecanum.sizing import size_motor
from mecanum.surface import SURFACE_PRESETS, Surface
from mecanum.tracking import TrackingController, track

EVIL = "<script>alert('x')</script> & \"q\""
CONCRETE = SURFACE_PRESETS["concrete"]
VEH = mc.paper_table_1()


def parsed(obj) -> tuple[str, ET.Element]:
    """The HTML of ``obj`` and its XML tree (raises if not well-formed)."""
    h = obj._repr_html_()
    assert isinstance(h, str) and h.startswith("<div")
    return h, ET.fromstring(h)


def text_of(root: ET.Element) -> str:
    return " ".join("".join(root.itertext()).split())


def assert_escaped(h: str) -> None:
    assert "<script>" not in h and "&lt;script&gt;" in h and "&amp;" in h


def test_trajectory_shows_model_numbers_path_and_escapes_names():
    veh = replace(VEH, name=EVIL)
    surf = replace(CONCRETE, name="floor <b>")
    tr = mc.simulate(veh, surf, [0.1] * 4, 4.0, 2e-3)
    h, root = parsed(tr)
    assert_escaped(h)
    assert "floor &lt;b&gt;" in h
    txt = text_of(root)
    s = tr.summary()
    for x in (s["final_speed_m_s"], s["distance_m"], s["max_adhesion_use"]):
        assert display.num(x) in txt
    assert "model exact" in txt and "dt 0.002 s" in txt and "duration 4 s" in txt
    svg = root.find("{http://www.w3.org/2000/svg}svg")
    assert svg is not None and len(svg.findall("{http://www.w3.org/2000/svg}polyline")) == 1
    assert "adhesion exceeded" not in txt and "stalled" not in txt
    r = repr(tr)
    assert "\n" not in r and "[" not in r.split("(")[0]


def test_trajectory_warnings_are_highlighted():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mc.validity.PhysicsValidityWarning)
        slipping = mc.simulate(VEH, "marble", [1.0] * 4, 0.2, 2e-3)
        stalled = mc.simulate(VEH, CONCRETE, [0.05] * 4, 0.2, 2e-3)  # below breakaway
    h, root = parsed(slipping)
    assert "adhesion exceeded from t = 0 s" in text_of(root) and "&#9888;" in h
    assert "use model='slip'" in text_of(root)
    _, root = parsed(stalled)
    assert "stalled: held at rest from t = 0 s" in text_of(root)


def test_batch_vehicle_surface_motor():
    batch = mc.simulate_batch([VEH] * 3, [CONCRETE] * 3, np.full((3, 4), 0.1), 1.0, 2e-3)
    h, root = parsed(batch)
    txt = text_of(root)
    assert "vehicles 3" in txt and display.num(batch.states[-1, 2, 0]) in txt
    r = repr(batch)
    assert r == "<BatchTrajectory vehicles=3 samples=501 duration=1 s>"

    _, root = parsed(VEH)
    txt = text_of(root)
    assert "6.6 kg" in txt and "45" in txt and display.num(VEH.wheels[0].load_N) in txt
    h, _ = parsed(replace(VEH, name=EVIL))
    assert_escaped(h)

    evil_surface = Surface(EVIL, 0.02, 0.06, 0.5, 0.4, provenance={"rolling": EVIL})
    h, root = parsed(evil_surface)
    assert_escaped(h) and "0.02" in text_of(root) and "s/m" in text_of(root)

    m = mc.Motor.from_stall(stall_torque_Nm=0.2, no_load_speed_rad_s=400.0, voltage_V=24.0,
                            name=EVIL)  # fmt: skip
    h, root = parsed(m)
    assert_escaped(h)
    assert display.num(m.stall_wheel_torque_Nm) in text_of(root)


def test_tracking_result_shows_metrics_and_the_reference():
    path = T.line(10.0)
    res = track(VEH, CONCRETE, path, TrackingController(kind="pid"), 2.0, 2e-3,
                initial=(0.0, 0.05, 0.0, 0.0, 0.0, 0.0))  # fmt: skip
    h, root = parsed(res)
    txt = text_of(root)
    assert "controller pid" in txt and "path line" in txt
    assert display.num(res.metrics["rms_cross_track_m"]) in txt
    svg = root.find("{http://www.w3.org/2000/svg}svg")
    assert len(svg.findall("{http://www.w3.org/2000/svg}polyline")) == 2  # run + reference
    assert repr(res).startswith("<TrackingResult model=exact") and "\n" not in repr(res)


def _estimate(**kw) -> Estimate:
    base = dict(surface=EVIL, method="tilt", direction="longitudinal", coefficient="adhesion",
                estimate=0.4567, std_error=0.0123, ci_low=0.43, ci_high=0.48, n=5, dof=4.0,
                std_error_stat=0.012, std_error_resolution=0.001,
                trial_values=np.linspace(0.4, 0.5, 5))  # fmt: skip
    base.update(kw)
    return Estimate(**base)


def test_identification_results_and_their_warnings():
    e = _estimate()
    h, root = parsed(e)
    assert_escaped(h)
    txt = text_of(root)
    assert "0.4567" in txt and "0.0123" in txt and "0.43 … 0.48" in txt
    assert repr(e).startswith("<Estimate ") and "array" not in repr(e)
    flagged = _estimate(
        surface="wood",
        coefficient="rolling_F0",
        method="drive-log",
        direction="",
        extra={"not_identifiable": "the log holds one speed; log two speeds"},
    )
    table = display.Estimates([e, flagged])
    h, root = parsed(table)
    assert "not identifiable: the log holds one speed" in text_of(root)
    assert display.html([e, flagged]) == h

    fit = LogFit(
        names=("rolling_K_s_per_m", "rolling_F0"), values=np.array([0.0307, 0.0926]),
        cov=np.diag([1e-6, 4e-6]), speed_offsets_rad_s=np.zeros(4), noise_sd=np.ones(4),
        residual_rms=np.array([0.1, 0.2, 0.3, 0.4]), t=np.arange(100.0),
        measured_rates=np.zeros((100, 4)), fitted_rates=np.zeros((100, 4)), bandwidth=3,
        dof=97.0, dt_s=1e-3, n_simulations=42, wall_s=1.5, converged=False,
        message=EVIL,
    )  # fmt: skip
    h, root = parsed(fit)
    assert_escaped(h)
    txt = text_of(root)
    assert "0.0307" in txt and "0.001" in txt and "0.002" in txt  # sqrt of the diagonal
    assert "simulations 42" in txt and "did not converge" in txt
    assert repr(fit).startswith("<LogFit rolling_K_s_per_m=0.0307") and "\n" not in repr(fit)


def test_sweep_sizing_and_inverse_dynamics(tmp_path):
    from mecanum.sweeps import build_plan, run_scenario_sweep

    plan = build_plan(
        {
            "duration_s": 1.0,
            "dt_s": 0.002,
            "drive": {"torques_Nm": [0.1] * 4},
            "sweep": {"vary": {"drive.torques_Nm": [[0.05] * 4, [0.1] * 4]}},
        }
    )
    out = run_scenario_sweep(plan, tmp_path / "s", pilot=False, figures=False)
    h, root = parsed(out)
    txt = text_of(root)
    assert "cases 2" in txt and "method grid" in txt
    st = out.summary["outputs"]["final_speed_m_s"]
    assert display.num(st["max"]) in txt
    assert "50 % of cases held at rest" in txt  # 0.05 N m is below breakaway
    assert repr(out).startswith("<SweepOutcome 2 cases")

    res = size_motor(VEH, CONCRETE, T.line(2.0), speed_m_s=0.5, accel_m_s2=0.5, dt_s=1e-2)
    h, root = parsed(res)
    txt = text_of(root)
    assert display.num(res.peak_torque_Nm[0]) in txt and "grip sufficient" in txt
    assert repr(res).startswith("<SizingResult")

    weak = mc.Motor.from_stall(stall_torque_Nm=0.005, no_load_speed_rad_s=100.0, voltage_V=12.0)
    t = np.linspace(0.0, 1.0, 11)
    inv = inverse_dynamics(VEH, CONCRETE, t, [1.0, 0.0, 0.0], motor=weak)
    h, root = parsed(inv)
    txt = text_of(root)
    assert "motor saturates" in txt
    assert display.num(np.max(np.abs(inv.torques[:, 0]))) in txt
    assert repr(inv).startswith("<InverseDynamics") and "\n" not in repr(inv)


def test_numbers_and_sketch_edge_cases():
    assert display.num(None) == display.num(math.nan) == "&#8211;"
    assert display.num(math.inf) == "&#8734;" and display.num(1.23456789) == "1.235"
    assert display.sketch_path(np.array([np.nan]), np.array([np.nan])) == ""
    ET.fromstring(display.sketch_path(np.zeros(3), np.zeros(3)))  # a point: no division by 0
    with pytest.raises(TypeError):
        display.html(object())
