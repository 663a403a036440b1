"""The paper-reproduction report: Markdown and one self-contained HTML page that Chromium renders."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from natmo.bench.report import build_report
from natmo.errors import ConfigError


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    return build_report(out, only=["arm", "table1", "planner"])


def test_report_states_each_claim_with_a_verdict(report):
    md = (report / "report.md").read_text()
    assert "| 1-DOF arm (Figs. 3-5) | reproduced |" in md
    assert "| Table I: relevant coordinates | reproduced |" in md
    assert "| Planner: primitive prior vs uniform sampling | not run |" in md
    assert "overshoot beyond the goal interval 0.00 deg" in md
    assert (report / "fig_0_0.png").stat().st_size > 5000


def test_html_is_self_contained_and_renders_in_headless_chromium(report, tmp_path):
    page = (report / "report.html").read_text()
    assert page.count("data:image/png;base64,") == 1 and "src='http" not in page
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        pytest.skip("Debian's chromium is not installed (apt-get install chromium); .ci/run installs it")
    flags = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--no-first-run",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={tmp_path / 'profile'}",
    ]
    dom = subprocess.run(
        [chromium, *flags, "--dump-dom", (report / "report.html").as_uri()], capture_output=True, text=True, timeout=120
    ).stdout
    assert "<h1>natmo: the paper's results, reproduced</h1>" in dom and dom.count("<section>") == 3
    shot = tmp_path / "shot.png"
    subprocess.run(
        [chromium, *flags, f"--screenshot={shot}", "--window-size=1000,1400", (report / "report.html").as_uri()],
        capture_output=True,
        timeout=120,
    )
    from PIL import Image

    img = Image.open(shot).convert("L")
    lo, hi = img.getextrema()
    assert img.size == (1000, 1400) and hi - lo > 100  # text and figures drawn, not a blank page


def test_report_refuses_unknown_sections_and_bad_folders(tmp_path):
    with pytest.raises(ConfigError, match=r"unknown report section\(s\) \['poetry'\]"):
        build_report(tmp_path, only=["poetry"])
    with pytest.raises(ConfigError, match="not a natmo bench folder"):
        build_report(tmp_path, bench=tmp_path)
