"""Reports open in headless Chromium and every figure loads (Debian: chromium, chromium-driver).

Skipped, with the reason printed (pytest -ra), where no Chromium is installed; .ci/run
installs it when missing.
"""

import pytest

from sizing import catalog
from sizing.components import pwm
from sizing.envelope import operating_envelope
from sizing.report import Document, check_html, write_html
from sizing.report import figures
from sizing.report.browser import browser_check, find_chromium

needs_chromium = pytest.mark.skipif(
    find_chromium() is None,
    reason="headless Chromium not installed (apt-get install -y chromium chromium-driver); "
           "browser check of the reports skipped")


def _document():
    motor = catalog.get_motor("MM_305015")
    drive = catalog.get_drive("Elmo Ocarina 15/100")
    env = operating_envelope(motor, [48.0, 80.0], drive, pwm.scaling_law_inductor(0.082e-3, 30.0),
                             n_points=60)
    doc = Document("Browser check")
    doc.heading("Envelope").figure(figures.envelope_figure(env), "env", "Envelope [rpm, mN·m]")
    doc.table(["a", "b"], [["1", "2"]], caption="t")
    doc.figure(figures.bar_figure(["motor", "screw"], [0.3, 0.1], xlabel="mass [kg]", title="m"),
               "mass", "Mass breakdown [kg]")
    return doc


@needs_chromium
def test_figures_load_in_headless_chromium(tmp_path):
    path = write_html(_document(), tmp_path / "report.html")
    result = browser_check(path)
    assert result["title"] == "Browser check"
    assert len(result["images"]) == 2 and result["all_images_ok"], result["images"]
    assert all(i["naturalWidth"] > 500 for i in result["images"])


@needs_chromium
def test_browser_check_detects_a_broken_image(tmp_path):
    path = write_html(_document(), tmp_path / "ok.html")
    broken = path.read_text(encoding="utf-8").replace("data:image/png;base64,", "data:image/png;base64,AAAA", 1)
    assert check_html(broken)          # the static check flags it ...
    bad = tmp_path / "bad.html"
    bad.write_text(broken, encoding="utf-8")
    result = browser_check(bad)        # ... and so does the browser
    assert [i["ok"] for i in result["images"]] == [False, True]
    assert not result["all_images_ok"]
