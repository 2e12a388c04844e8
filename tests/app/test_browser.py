"""The HTML outputs as a person sees them: ``report.html`` and ``build_sheet.html`` rendered in
headless Chromium (Debian's ``chromium``; ``.ci/run`` installs it).

Each page is screenshot at 1280 x 2000 and must not be blank; a copy of it with a small probe
script (added before ``</body>``) reports, after the page has loaded, every image that did not
decode and the right edge of every table, read back from ``--dump-dom``: a figure that does not
decode or a table wider than the window fails the test. (The transfer gap writes no page, only
``transfer_gap.json`` and two PNG figures.)
"""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from codesign.search import load_study, run_worker
from tests.conftest import ROOT, TINY

pytestmark = pytest.mark.slow

CHROMIUM = next(
    (shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome") if shutil.which(n)), None
)
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="no headless Chromium (Debian: apt-get install chromium; .ci/run installs it)"
)
WIDTH, HEIGHT = 1280, 2000

PROBE = """<script>
window.addEventListener("load", function () {
  var images = Array.prototype.slice.call(document.images);
  var tables = Array.prototype.slice.call(document.querySelectorAll("table"));
  var result = {
    viewport: document.documentElement.clientWidth,
    page: document.documentElement.scrollWidth,
    tables: tables.map(function (t) { return Math.ceil(t.getBoundingClientRect().right); }),
    images: images.length,
    broken: images.filter(function (i) { return !i.complete || i.naturalWidth === 0; })
      .map(function (i) { return i.alt || i.src.slice(0, 60); }),
    text: document.body.innerText.length
  };
  var out = document.createElement("pre");
  out.id = "codesign-probe";
  out.textContent = JSON.stringify(result);
  document.body.appendChild(out);
});
</script>"""


def _chromium(*args: str, tmp: Path) -> subprocess.CompletedProcess[str]:
    assert CHROMIUM is not None
    return subprocess.run(
        [CHROMIUM, "--headless", "--disable-gpu", "--no-sandbox", "--disable-dev-shm-usage",
         "--hide-scrollbars", f"--user-data-dir={tmp / 'chromium-profile'}", f"--window-size={WIDTH},{HEIGHT}",
         "--virtual-time-budget=10000", *args],
        capture_output=True, text=True, timeout=180,
    )  # fmt: skip


def render(page: Path, tmp: Path) -> tuple[dict[str, Any], np.ndarray]:
    """The probe's findings on ``page`` and its screenshot as an RGB(A) array."""
    text = page.read_text(encoding="utf-8")
    probed = page.with_name(f"probed_{page.name}")  # beside it: relative links still resolve
    at = text.rfind("</body>")
    probed.write_text(text[:at] + PROBE + text[at:] if at >= 0 else text + PROBE, encoding="utf-8")
    dom = _chromium("--dump-dom", probed.as_uri(), tmp=tmp)
    found = re.search(r'<pre id="codesign-probe">(.*?)</pre>', dom.stdout, re.S)
    assert found, f"{page.name}: the probe did not run: {dom.stderr[-2000:]}"
    probe: dict[str, Any] = json.loads(html.unescape(found[1]))
    shot = tmp / f"{page.stem}.png"
    _chromium(f"--screenshot={shot}", page.as_uri(), tmp=tmp)
    assert shot.is_file(), f"{page.name}: no screenshot"
    import matplotlib.image

    return probe, np.asarray(matplotlib.image.imread(shot))


def check_page(page: Path, tmp: Path, *, min_images: int) -> dict[str, Any]:
    probe, shot = render(page, tmp)
    assert probe["broken"] == [], f"{page.name}: figures that did not decode: {probe['broken']}"
    assert probe["images"] >= min_images, probe
    wide = [right for right in probe["tables"] if right > probe["viewport"]]
    assert not wide, f"{page.name}: tables wider than the {probe['viewport']} px window: {wide}"
    assert probe["page"] <= probe["viewport"], f"{page.name}: the page scrolls sideways: {probe}"
    assert probe["text"] > 200, probe
    rgb = np.round(shot[..., :3] * 255).astype(np.uint8).reshape(-1, 3)
    colours = len(np.unique(rgb, axis=0))
    inked = float(np.mean(rgb.min(axis=1) < 250))
    assert colours > 20 and inked > 0.01, (
        f"{page.name}: blank screenshot ({colours} colours, {inked:.1%} inked)"
    )
    probe.update(colours=colours, inked=inked)
    return probe


def _cli(*args: str, cwd: Path) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "codesign.app.cli", *args], capture_output=True, text=True, cwd=cwd
    )
    assert result.returncode == 0, result.stderr


@needs_chromium
def test_report_html_in_a_browser(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # the study's default storage, runs/, lands here
    uniform = (ROOT / "morphologies/uniform.toml").as_posix()
    bodies = tmp_path / "paper_bodies.toml"
    bodies.write_text(
        f'name = "paper_bodies"\nbase = "{uniform}"\nn_trials = 2\nanalyses = ["series", "per_joint"]\n'
        + TINY
        + '[sampler]\nname = "grid"\n'
        + '[[parameters]]\nname = "body"\n'
        + "[parameters.presets.flex]\njoints = { stiffness_Nm_per_rad = 0.3024, damping_Nms_per_rad = 0.0504 }\n"
        + "[parameters.presets.rigid]\njoints = { stiffness_Nm_per_rad = 2.7666, damping_Nms_per_rad = 0.3209 }\n"
        + '[[parameters]]\nname = "input"\n[parameters.presets.rapid]\ninput = { period_s = 1.0 }\n'
    )
    assert run_worker(load_study(bodies)) == 2
    _cli("report", str(bodies), "--out", "report", cwd=tmp_path)
    page = tmp_path / "report/report.html"
    check_page(page, tmp_path, min_images=page.read_text().count("<img"))


@needs_chromium
def test_build_sheet_html_in_a_browser(tmp_path: Path) -> None:
    spec = ROOT / "morphologies/paper_best.toml"
    _cli("build-sheet", str(spec), "--out", "sheet", "--mc-samples", "100", cwd=tmp_path)
    check_page(tmp_path / "sheet/build_sheet.html", tmp_path, min_images=0)


@needs_chromium
def test_the_checks_fail_on_a_broken_figure_a_wide_table_and_a_blank_page(tmp_path: Path) -> None:
    text = "<p>" + "words " * 100 + "</p>"
    bad_figure = '<img alt="claim 1" src="data:image/png;base64,iVBORw0KGgoAAAA">'
    wide = "<table style='width:3000px'><tr><td>x</td></tr></table>"
    cases = {
        "figure.html": (text + bad_figure, "figures that did not decode: \\['claim 1'\\]"),
        "wide.html": (text + wide, "tables wider than the 1280 px window"),
        "blank.html": ("<p style='color:#fff'>" + "words " * 100 + "</p>", "blank screenshot"),
    }
    for name, (body, message) in cases.items():
        page = tmp_path / name
        page.write_text(f"<!DOCTYPE html><html><head><meta charset='utf-8'></head><body>{body}</body></html>")
        with pytest.raises(AssertionError, match=message):
            check_page(page, tmp_path, min_images=0)
