"""`mecanum reproduce` end to end (reduced setting), and its report opened in a browser."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("repro") / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "mecanum", "reproduce", "--quick", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out


def test_every_step_wrote_its_outputs(reproduced: Path) -> None:
    for name in [
        "report.html",
        "reproduce.json",
        "table1_vehicle.csv",
        "table3_4_adhesion_paper.csv",
        "table2_4_adhesion_synthetic.csv",
        "table5_6_rolling.csv",
        "roller_angle/fig5_vx_vy.png",
        "roller_angle/fig6_speed_40_45.png",
        "roller_angle/fig7_time_to_two_thirds.png",
        "tracking/path.png",
        "tracking/memberships.png",
        "tracking/control_surface.png",
        "errata/errata.json",
    ]:
        assert (reproduced / name).is_file(), name
    assert not list(reproduced.parent.glob(".*staging")), "staging folder left behind"


def test_numbers_agree_with_closed_forms(reproduced: Path) -> None:
    """Steady speed and time to 2/3 of it in the study equal the closed forms of DESIGN.md 3
    (exact model: no roller-angle dependence; printed model: m/(2 sin^2 d) + 4 J1/R^2)."""
    import numpy as np

    from mecanum import paper_table_1, surface_preset

    df = pd.read_csv(reproduced / "roller_angle" / "roller_angle_summary.csv")
    v = paper_table_1()
    s = surface_preset("concrete")
    p, r, j1 = v.loads_N[0], v.radii_m[0], v.spin_inertias_kgm2[0]
    v_star = (0.1 / (p * r) - s.rolling_F0) / s.rolling_K_s_per_m
    assert v_star == pytest.approx(1.17, rel=1e-9)  # the paper's section 3 number
    conc = df[df["surface"] == "concrete"]
    angle_col, speed_col, t23_col = "delta_1_deg", "v_star_m_s", "t_two_thirds_s"
    assert len(conc) >= 4  # both models at >= 2 angles
    for _, row in conc.iterrows():
        d = np.radians(float(row[angle_col]))
        m_eff = v.mass_kg + 4 * j1 / r**2
        if row["model"] == "paper":
            m_eff = v.mass_kg / (2 * np.sin(d) ** 2) + 4 * j1 / r**2
        tau = m_eff / (4 * s.rolling_K_s_per_m * p)
        assert float(row[speed_col]) == pytest.approx(v_star, rel=2e-3)
        assert float(row[t23_col]) == pytest.approx(tau * np.log(3.0), rel=2e-3)


def test_report_has_every_table_and_no_external_resource(reproduced: Path) -> None:
    html = (reproduced / "report.html").read_text(encoding="utf-8")
    for table_id in [
        "table-1",
        "table-3-4",
        "table-2-4",
        "table-5-6",
        "tracking-comparison",
        "rule-table",
        "missing-data",
        "run-info",
    ]:
        assert f'id="{table_id}"' in html, table_id
    for n in range(1, 6):
        assert f'id="erratum-{n}"' in html
    # self-contained: every image is a data URI, nothing is fetched
    srcs = re.findall(r'<img[^>]+src="([^"]+)"', html)
    assert len(srcs) >= 15
    assert all(s.startswith("data:image/png;base64,") for s in srcs)
    assert not re.search(r'(src|href)="(https?:)?//', html)
    assert "did not survive" in html


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def test_report_renders_in_headless_chromium(reproduced: Path, tmp_path: Path) -> None:
    """Open the report in a real browser: every figure decodes, every table is present."""
    browser = _chromium()
    if browser is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed (.ci/run installs Debian's chromium)")
        pytest.skip("chromium not installed on this machine")
    # A copy with a probe script appended (the report itself has no script).
    probe = """
<script>
window.addEventListener('load', () => {
  const imgs = Array.from(document.images);
  const res = {images: imgs.length,
               broken: imgs.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.alt),
               tables: Array.from(document.querySelectorAll('table')).map(t => t.id)};
  const pre = document.createElement('pre'); pre.id = 'probe-result';
  pre.textContent = JSON.stringify(res); document.body.appendChild(pre);
});
</script>"""
    html = (reproduced / "report.html").read_text(encoding="utf-8")
    page = tmp_path / "probe.html"
    page.write_text(html.replace("</body>", probe + "</body>"), encoding="utf-8")
    proc = subprocess.run(
        [
            browser,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            f"--user-data-dir={tmp_path / 'profile'}",
            "--virtual-time-budget=15000",
            "--dump-dom",
            page.as_uri(),
        ],
        capture_output=True,
        text=True,
        timeout=180,
    )
    m = re.search(r'<pre id="probe-result">(.*?)</pre>', proc.stdout, re.S)
    assert m, proc.stderr[-2000:]
    res = json.loads(m.group(1).replace("&quot;", '"'))
    assert res["images"] >= 15
    assert res["broken"] == []
    for table_id in ["table-1", "table-3-4", "table-2-4", "table-5-6", "tracking-comparison"]:
        assert table_id in res["tables"]


def test_shipped_package_data_matches_examples() -> None:
    """The data the installed package carries are the example files (no drift)."""
    from mecanum.studies.reproduce import data_file

    assert (
        data_file("paper_table3.csv").read_bytes()
        == (ROOT / "examples" / "data" / "paper_table3.csv").read_bytes()
    )
    assert (
        data_file("track_sinusoid.toml").read_bytes()
        == (ROOT / "examples" / "track_sinusoid.toml").read_bytes()
    )
