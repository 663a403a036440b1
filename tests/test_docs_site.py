"""The documentation site builds with ``mkdocs build --strict`` and renders in headless Chromium.

The build runs once per session into a temporary folder (about ten seconds: mkdocstrings reads
the sources, nothing is imported). Chromium opens the home page and an environment's page from
``file://`` and dumps the DOM after scripts ran: each must show its title and its table. Both
tests skip, saying why, where mkdocs (the ``docs`` extra) or Chromium is not installed; ``.ci/run``
installs both.
"""

from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.test_docs import private_references

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


def _missing_docs_extra() -> str | None:
    for module in ("mkdocs", "material", "mkdocstrings", "mkdocstrings_handlers.python"):
        try:
            found = importlib.util.find_spec(module) is not None
        except ModuleNotFoundError:
            found = False
        if not found:
            return f"{module} is not installed (pip install -e '.[docs]'); .ci/run installs it"
    return None


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    missing = _missing_docs_extra()
    if missing:
        pytest.skip(missing)
    out = tmp_path_factory.mktemp("site")
    build = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
    )
    assert build.returncode == 0, f"mkdocs build --strict failed:\n{build.stdout[-4000:]}\n{build.stderr[-6000:]}"
    return out


def test_the_site_builds_strictly_with_every_page(site):
    for page in ("index.html", "getting-started.html", "method.html", "environments/ladder-climb.html"):
        assert (site / page).is_file(), page
    api = (site / "api" / "envs.html").read_text(encoding="utf-8")
    assert "HumanoidEnv" in api and "grasp_tolerance" in api  # generated from the docstrings
    for page in site.rglob("*.html"):
        if "api" not in page.relative_to(site).parts:  # the API pages are the docstrings' own words
            text = re.sub(r"<[^>]+>", " ", page.read_text(encoding="utf-8"))
            assert [r for r in private_references(text) if r.startswith("commit")] == [], page


def _dom(chromium: str, page: Path, profile: Path) -> str:
    out = subprocess.run(
        [chromium, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", "--dump-dom", page.as_uri()],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout


def test_the_home_page_and_an_environment_page_render_in_chromium(site, tmp_path):
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        pytest.skip("Debian's chromium is not installed (apt-get install chromium); .ci/run installs it")
    home = _dom(chromium, site / "index.html", tmp_path / "profile")
    assert "<h1" in home and "natmo" in home
    assert "<table" in home and ">claim (paper)</th>" in home  # the generated results table
    env = _dom(chromium, site / "environments" / "ladder-climb.html", tmp_path / "profile")
    assert re.search(r"<h1[^>]*>LadderClimb-v0", env)
    tables = env.count("<table")
    assert tables >= 4 and "Box(-1.0, 1.0, (32,), float32)" in env
    assert "right hand grasp" in env and "n_target_rungs" in env  # the action and the arguments tables
