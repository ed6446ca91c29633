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
        "tracking/fig13_path.png",
        "vehicle_schematic.png",
        "tracking/memberships.png",
        "tracking/control_surface.png",
        "errata/errata.json",
    ]:
        assert (reproduced / name).is_file(), name
    assert not list(reproduced.parent.glob(".*staging")), "staging folder left behind"


def test_numbers_agree_with_closed_forms(reproduced: Path) -> None:
    """Steady speed and time to 2/3 of it in the study equal the closed forms of docs/design.md 3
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
    assert len(srcs) >= 7  # quick mode: the paper's figures and the schematic
    assert all(s.startswith("data:image/png;base64,") for s in srcs)
    assert not re.search(r'(src|href)="(https?:)?//', html)
    assert "did not survive" in html


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


_PROBE = """
<script>
window.addEventListener('load', () => {
  const page = document.documentElement.clientWidth;
  const wide = Array.from(document.body.querySelectorAll('*'))
    .filter(e => e.getBoundingClientRect().right > page + 1)
    .map(e => e.tagName + (e.id ? '#' + e.id : ''));
  const imgs = Array.from(document.images);
  const figs = Array.from(document.querySelectorAll('figure'));
  const res = {images: imgs.length, page: page, wide: wide,
               scroll: document.documentElement.scrollWidth,
               broken: imgs.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.alt),
               tables: Array.from(document.querySelectorAll('table')).map(t => t.id),
               paper_figures: figs.map(f => f.dataset.paperFigure).filter(x => x),
               captions: figs.map(f => [f.querySelector('img').dataset.file,
                                        f.querySelector('figcaption').textContent]),
               first_section: document.querySelector('section').id,
               first_table: document.querySelector('table').id};
  const pre = document.createElement('pre'); pre.id = 'probe-result';
  pre.textContent = JSON.stringify(res); document.body.appendChild(pre);
});
</script>"""


def _render(report: Path, tmp_path: Path, width: int) -> dict:
    """Open the report in headless Chromium at ``width`` px; what the probe script saw."""
    import html as html_mod

    browser = _chromium()
    if browser is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed (.ci/run installs Debian's chromium)")
        pytest.skip("chromium not installed on this machine")
    # A copy with a probe script appended (the report itself has no script).
    text = report.read_text(encoding="utf-8")
    page = tmp_path / f"probe{width}.html"
    page.write_text(text.replace("</body>", _PROBE + "</body>"), encoding="utf-8")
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
            "--hide-scrollbars",
            f"--window-size={width},900",
            f"--user-data-dir={tmp_path / f'profile{width}'}",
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
    return json.loads(html_mod.unescape(m.group(1)))


@pytest.fixture(scope="module")
def rendered(reproduced: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[int, dict]:
    """The report seen at 1400 px (a desktop window) and 700 px (a narrow one)."""
    tmp = tmp_path_factory.mktemp("chromium")
    return {w: _render(reproduced / "report.html", tmp, w) for w in (1400, 700)}


def test_report_renders_in_headless_chromium(rendered: dict[int, dict]) -> None:
    """Open the report in a real browser: every figure decodes, every table is present."""
    res = rendered[1400]
    assert res["images"] >= 7
    assert res["broken"] == []
    for table_id in ["table-1", "table-3-4", "table-2-4", "table-5-6", "tracking-comparison"]:
        assert table_id in res["tables"]


@pytest.mark.parametrize("width", [1400, 700])
def test_no_element_is_wider_than_the_page(rendered: dict[int, dict], width: int) -> None:
    res = rendered[width]
    assert res["page"] == width
    assert res["wide"] == [], f"wider than the {width} px page: {res['wide'][:10]}"
    assert res["scroll"] <= width


def test_headline_table_first_and_figures_in_paper_order(rendered: dict[int, dict]) -> None:
    res = rendered[1400]
    assert res["first_section"] == "headline"
    assert res["first_table"] == "headline-table"
    assert res["paper_figures"] == ["5", "6", "7", "9-11", "12", "13"]
    # the fuzzy-vs-PID comparison once; the rule table as a grid
    assert res["tables"].count("tracking-comparison") == 1
    assert "rule-table" in res["tables"]


def test_captions_say_what_the_figure_shows(rendered: dict[int, dict]) -> None:
    for file, caption in rendered[1400]["captions"]:
        stem = Path(file).stem
        assert stem not in caption, (file, caption)  # no "fig6_speed_40_45"
        assert not caption.endswith(stem.replace("_", " ")), (file, caption)  # no "- errors"
        assert len(caption.split()) >= 12, (file, caption)  # a sentence, not a label


def test_report_says_its_mode_and_links_the_csv_instead_of_dumping_it(
    reproduced: Path,
) -> None:
    html = (reproduced / "report.html").read_text(encoding="utf-8")
    assert 'data-mode="quick"' in html and "Produced in quick mode" in html
    # the sections beyond the paper say that quick mode skipped them, and how to get them
    for anchor in ("tuning", "wheel-slip", "validation"):
        part = html.split(f'id="{anchor}"', 1)[1].split("</section>", 1)[0]
        assert "Skipped in quick mode" in part and "without --quick" in part, anchor
    links = re.findall(r'<a href="([^"#]+\.csv)"', html)
    assert "roller_angle/roller_angle_summary.csv" in links
    for link in links:
        assert (reproduced / link).is_file(), link
    # no raw dump: no table in the report has more than 40 rows
    for body in re.findall(r"<tbody>(.*?)</tbody>", html, re.S):
        assert body.count("<tr>") <= 40
    # "Fig. 13" only on the paper's case (one figure), not on every tracking figure
    captions = re.findall(r"<figcaption>(.*?)</figcaption>", html, re.S)
    assert sum(c.startswith("Fig. 13") for c in captions) == 1


def test_torque_patterns_of_the_schematic_push_the_way_they_are_named() -> None:
    """The schematic draws J^T M: forward pushes +x only, lateral +y only, yaw +z only
    (the patterns of mecanum.kinematics, checked against the Jacobian, for any roller angle
    and a vehicle longer than wide)."""
    import numpy as np

    from mecanum import paper_table_1
    from mecanum.kinematics import PATTERNS
    from mecanum.plots.schematic import body_wrench

    for angle in (30.0, 45.0, 60.0):
        v = paper_table_1(roller_angle_deg=angle)
        for name, axis in (("forward", 0), ("lateral", 1), ("yaw", 2)):
            w = body_wrench(v, PATTERNS[name])
            assert w[axis] > 0
            assert np.allclose(np.delete(w, axis), 0.0, atol=1e-12 * abs(w[axis]))


def test_schematic_draws_on_the_axes_given() -> None:
    from matplotlib.figure import Figure

    from mecanum.plots.schematic import plot_torque_patterns, plot_vehicle_schematic

    ax = Figure().subplots()
    assert plot_vehicle_schematic(pattern="yaw", ax=ax) is ax
    assert len(ax.patches) >= 6  # body, four wheels and the yaw arrow
    fig = Figure()
    assert plot_torque_patterns(fig=fig) is fig
    assert len(fig.axes) == 4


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
