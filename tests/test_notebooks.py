"""The example notebooks of docs/notebooks/ run top to bottom and show what they claim.

Each notebook is stored without outputs and has one cell tagged ``parameters`` (run
settings); the test appends shorter settings to it, executes the notebook with nbclient in
a fresh kernel, and reads the JSON the last cell prints after ``RESULT``. The assertions are
physical facts, checked against closed forms that the test computes itself: the steady
speed of paper section 3 (1.17 m/s), the time constant of straight motion, the printed
model's roller-angle-dependent inertia (erratum 1), the coefficients behind synthetic floor
trials, the kinematics of a vehicle built from its dimensions.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

nbformat = pytest.importorskip("nbformat", reason="nbformat is not installed (test extra)")
nbclient = pytest.importorskip("nbclient", reason="nbclient is not installed (test extra)")
pytest.importorskip("ipykernel", reason="ipykernel is not installed (test extra)")

NOTEBOOKS = Path(__file__).resolve().parents[1] / "docs" / "notebooks"

#: Shorter settings for the test run (appended to the notebook's ``parameters`` cell).
SHORT = {
    "quick_start": {"duration_s": 12.0, "dt_s": 2e-3},
    "identification": {"surfaces": ["concrete"], "duration_s": 10.0, "dt_s": 2e-3},
    "fuzzy_tracking": {"duration_s": 12.0},
    "your_own_robot": {"duration_s": 8.0, "dt_s": 2e-3},
}


def _run(name: str, tmp_path: Path) -> dict[str, Any]:
    book = nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)
    params = [c for c in book.cells if "parameters" in c.get("metadata", {}).get("tags", [])]
    assert len(params) == 1, f"{name}: exactly one cell tagged 'parameters'"
    overrides = "\n".join(f"{k} = {v!r}" for k, v in SHORT[name].items())
    params[0].source += "\n# test settings\n" + overrides
    client = nbclient.NotebookClient(
        book,
        timeout=180,
        kernel_name="python3",
        resources={"metadata": {"path": str(tmp_path)}},
    )
    client.execute()
    text = "".join(
        out.get("text", "")
        for cell in book.cells
        if cell.cell_type == "code"
        for out in cell.get("outputs", [])
        if out.get("output_type") == "stream"
    )
    lines = [ln for ln in text.splitlines() if ln.startswith("RESULT ")]
    assert len(lines) == 1, f"{name}: one RESULT line expected"
    images = sum(
        1
        for cell in book.cells
        for out in cell.get("outputs", [])
        if "image/png" in out.get("data", {})
    )
    result = json.loads(lines[0][len("RESULT ") :])
    result["_images"] = images
    result["_html"] = [
        out["data"]["text/html"]
        for cell in book.cells
        for out in cell.get("outputs", [])
        if "text/html" in out.get("data", {})
    ]
    return result


def test_notebooks_are_stored_without_outputs() -> None:
    books = sorted(NOTEBOOKS.glob("*.ipynb"))
    assert {b.stem for b in books} == set(SHORT)
    for path in books:
        book = nbformat.read(path, as_version=4)
        for cell in book.cells:
            if cell.cell_type == "code":
                assert not cell.outputs and cell.execution_count is None, path.name


def test_quick_start(tmp_path: Path) -> None:
    r = _run("quick_start", tmp_path)
    assert r["duration_s"] == pytest.approx(12.0)
    assert r["samples"] == r["dataframe_rows"] == round(12.0 / 2e-3) + 1
    # paper section 3: 1.17 m/s under 0.1 N m per wheel on concrete
    assert r["steady_speed_closed_m_s"] == pytest.approx(1.17, abs=5e-3)
    # v(t) = v* (1 - exp(-t / tau)), tau = (m + 4 J1/R^2) / (4 K P), with the paper's numbers
    # recomputed here: m = 6.6 kg, J1 = 0.4 * 0.05^2 / 2, R = 0.05 m, P = 16.17 N
    k = 0.0263437  # the concrete preset's K [s/m] (calibrated to 1.17 m/s, 99 % at 20 s)
    tau = (6.6 + 4 * 5e-4 / 0.05**2) / (4 * k * 16.17)
    assert r["t23_closed_s"] == pytest.approx(tau * math.log(3), rel=1e-4)  # 4.77 s
    v_end = r["steady_speed_closed_m_s"] * (1 - math.exp(-12.0 / tau))
    assert r["final_speed_m_s"] == pytest.approx(v_end, rel=1e-4)
    assert abs(r["final_vy_m_s"]) < 1e-9 and abs(r["final_omega_rad_s"]) < 1e-9
    # erratum 1: the printed model moves m / (2 sin^2 40 deg) + 0.8 = 8.79 kg, not 7.40 kg
    tau_p = (6.6 / (2 * math.sin(math.radians(40)) ** 2) + 0.8) / (4 * k * 16.17)
    assert r["paper_t23_closed_s"] == pytest.approx(5.665, abs=2e-3)
    assert r["paper_final_speed_m_s"] == pytest.approx(
        r["steady_speed_closed_m_s"] * (1 - math.exp(-12.0 / tau_p)), rel=1e-3
    )
    assert r["paper_final_speed_m_s"] < r["final_speed_m_s"]
    assert r["max_adhesion_use"] < 1.0
    assert r["_images"] >= 3
    # the rich displays (mecanum.display): the run's card with its numbers, the vehicle's
    # and the floor's, each well-formed
    import xml.etree.ElementTree as ET

    from mecanum.display import num

    cards = {h.split("<b>", 1)[1].split("</b>", 1)[0]: h for h in r["_html"] if "<b>" in h}
    assert {"Trajectory", "Vehicle", "Surface"} <= set(cards)
    run = "".join(ET.fromstring(cards["Trajectory"]).itertext())
    assert "model exact" in run and "dt 0.002 s" in run and num(r["final_speed_m_s"]) in run
    assert "40" in "".join(ET.fromstring(cards["Vehicle"]).itertext())  # the roller angle


def test_identification(tmp_path: Path) -> None:
    r = _run("identification", tmp_path)
    # the synthetic trials were made from the concrete preset; its 95 % intervals cover it
    assert r["n_with_truth"] >= 6
    assert r["truth_in_ci"] >= r["n_with_truth"] - 1
    for key, err in r["relative_error"].items():
        limit = 0.25 if key.endswith("rolling_K_s_per_m") else 0.10
        assert err < limit, (key, err)
    lib = r["library"]["concrete"]
    assert lib["rolling_K_s_per_m"] > 0 and 0 < lib["rolling_F0"] < 0.1 / (16.17 * 0.05)
    # the simulation on the identified floor follows the closed form of those coefficients
    assert r["final_speed_identified_m_s"] == pytest.approx(
        r["final_speed_identified_closed_m_s"], rel=1e-3
    )
    assert r["final_speed_true_m_s"] == pytest.approx(r["final_speed_true_closed_m_s"], rel=1e-3)
    assert r["final_speed_identified_m_s"] == pytest.approx(r["final_speed_true_m_s"], rel=0.1)
    assert r["_images"] >= 1


def test_fuzzy_tracking(tmp_path: Path) -> None:
    r = _run("fuzzy_tracking", tmp_path)
    assert r["duration_s"] == pytest.approx(12.0)
    for kind in ("fuzzy", "pid"):
        m = r[kind]
        # both stay on the 0.5 m sinusoid after the first wavelength: errors of millimetres
        assert m["distance_along_path_m"] > m["settle_arc_length_m"] + 1.0, kind
        assert m["rms_cross_track_after_settle_m"] < 0.02, kind
        assert m["max_cross_track_after_settle_m"] < 0.05, kind
        assert m["max_adhesion_use"] < 1.0, kind  # no wheel slip predicted
    assert r["_images"] >= 1


def test_your_own_robot(tmp_path: Path) -> None:
    r = _run("your_own_robot", tmp_path)
    assert r["jacobian_error"] < 1e-12
    assert r["round_trip_error"] < 1e-12 and r["compatible_residual"] < 1e-12
    # one wheel 1 rad/s off: the residual is that error's component along the left null
    # vector (1, 1, -1, -1) / 2 of J, i.e. 1/2 rad/s
    assert r["incompatible_residual"] == pytest.approx(0.5, rel=1e-9)
    assert r["wheel_load_N"] == pytest.approx(20.0 * 9.80665 / 4)
    m_star = (0.5 / (r["wheel_load_N"] * 0.076) - 0.0928637) / 0.0263437
    assert r["rolling_speed_star_m_s"] == pytest.approx(m_star, rel=1e-5)
    for name, c in r["motions"].items():
        assert c["simulated"] == pytest.approx(c["closed_form"], rel=2e-3), name
        assert c["other_components_max"] < 1e-9, name  # pure motion, no coupling
        assert c["max_adhesion_use"] < 1.0, name
    assert r["_images"] >= 2
