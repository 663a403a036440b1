"""The paper-reproduction report: Markdown and one self-contained HTML page that Chromium renders."""

from __future__ import annotations

import io
import math
import re
import shutil
import subprocess
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from natmo.bench import markdown
from natmo.bench.naturalness import (
    NATURALNESS_MEASURES,
    all_pairs,
    contact_sequence,
    frame_step,
    naturalness_section,
    paired,
    read_rows,
    section_verdict,
    sequence_split,
    verdict,
)
from natmo.bench.report import build_report
from natmo.errors import ConfigError
from natmo.io import json_bytes
from natmo.metrics import ResultRow, write_csv
from natmo.world.measures import executed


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


# ---------------------------------------------------------------- the naturalness section (issue 18)

NAN = math.nan


def _results(folder, runs):
    """A hand-made results.csv: ``runs`` are (seed, sampler, success, validated, {column: value}),
    every naturalness measure's column 1.0 unless given."""
    ones = {c: 1.0 for m in NATURALNESS_MEASURES for c in (m, executed(m))}
    rows = [
        ResultRow(suite="hand", seed=seed, sampler=sampler, success=success, validated=validated, **(ones | values))
        for seed, sampler, success, validated, values in runs
    ]
    write_csv(folder / "results.csv", rows)
    return folder


# The prior lower on torque on 3 of 4 seeds (differences -1, -1, -1, +5: median -1); on peak |L| on 2
# of 4 (median 0); executed, its torque lower by 1.5 on the 3 seeds it executed to the end (seed 3 fell).
PRIOR_T, INTERP_T = [1.0, 2.0, 3.0, 10.0], [2.0, 3.0, 4.0, 5.0]
PRIOR_L, INTERP_L = [1.0, 1.0, 3.0, 3.0], [2.0, 2.0, 2.0, 2.0]


def _hand_runs(uniform_success=False):
    runs = []
    for s in range(4):
        prior = {
            "torque_integral": PRIOR_T[s],
            "ang_mom_peak": PRIOR_L[s],
            "torque_integral_executed": PRIOR_T[s] + 0.5,
        }
        other = {
            "torque_integral": INTERP_T[s],
            "ang_mom_peak": INTERP_L[s],
            "torque_integral_executed": INTERP_T[s] + 1,
        }
        other["still_limb_travel"] = NAN if s == 0 else 2.0  # unknown for seed 0: no pair there
        runs += [(s, "primitive", True, s != 3, prior), (s, "interpolated", True, True, other)]
        runs.append((s, "uniform", uniform_success, False, {"torque_integral": 100.0}))
    return runs


def test_paired_differences_on_hand_made_results(tmp_path):
    rows = read_rows(_results(tmp_path, _hand_runs()))
    t = paired(rows, "torque_integral", "interpolated")
    assert t.n == 4 and list(t.diff) == [-1.0, -1.0, -1.0, 5.0]
    assert t.median_diff == -1.0 and t.share_lower == 0.75 and verdict(t) == "lower"
    assert t.relative[0] == -0.5 and t.relative[3] == 1.0
    peak = paired(rows, "ang_mom_peak", "interpolated")
    assert peak.median_diff == 0.0 and peak.share_lower == 0.5 and verdict(peak) == "not lower"
    ex = paired(rows, "torque_integral", "interpolated", executed_values=True)
    assert ex.column == "torque_integral_executed" and [k[1] for k in ex.keys] == [0, 1, 2]  # seed 3 fell
    assert list(ex.diff) == [-1.5, -1.5, -1.5] and verdict(ex) == "lower"
    assert paired(rows, "still_limb_travel", "interpolated").n == 3  # a NaN value is no pair
    arms = paired(rows, "joint_travel_arms", "interpolated")  # equal on every seed: not lower
    assert arms.median_diff == 0.0 and arms.share_lower == 0.0 and verdict(arms) == "not lower"


def test_a_sampler_that_planned_nothing_or_did_not_run_has_no_pairs(tmp_path):
    rows = read_rows(_results(tmp_path / "a", _hand_runs(uniform_success=False)))
    u = paired(rows, "torque_integral", "uniform")
    assert u.n == 0 and math.isnan(u.median_diff) and verdict(u) == "no pairs: uniform planned no seed"
    result, lines = section_verdict(all_pairs(rows))
    assert "- prior vs uniform: uniform planned no seed: no pairs, nothing compared." in lines
    assert result == "not reproduced"  # peak |L| and arm travel are not lower than interpolated's
    no_uniform = [r for r in rows if r.sampler != "uniform"]
    assert verdict(paired(no_uniform, "torque_integral", "uniform")) == "no pairs: uniform was not run"
    no_interp = [replace(r, success=False) if r.sampler == "interpolated" else r for r in rows]
    result, lines = section_verdict(all_pairs(no_interp))
    assert result == "not reproduced"
    assert "- prior vs interpolated: interpolated planned no seed: no pairs, nothing compared." in lines
    only_prior = [r for r in rows if r.sampler == "primitive"]
    assert section_verdict(all_pairs(only_prior))[0] == "not run"  # no stand-in: nothing to judge the target on
    no_prior = _results(tmp_path / "b", [r for r in _hand_runs() if r[1] != "primitive"])
    assert naturalness_section(no_prior).verdict == "not run"


def test_the_verdict_is_reproduced_when_the_prior_is_lower_on_every_target_row(tmp_path):
    value = {"primitive": 1.0, "interpolated": 2.0}  # the prior lower by 1 on every measure and seed
    every = [c for m in NATURALNESS_MEASURES for c in (m, executed(m))]
    runs = [(s, smp, True, True, dict.fromkeys(every, v + s)) for s in range(4) for smp, v in value.items()]
    runs += [(s, "uniform", s == 0, False, {}) for s in range(4)]  # uniform plans seed 0, equal there
    rows = read_rows(_results(tmp_path, runs))
    result, lines = section_verdict(all_pairs(rows))
    assert lines[0] == "- prior vs interpolated: lower on 10 of the 10 target rows."  # 5 measures, planned and executed
    assert result == "not reproduced" and lines[1].startswith(
        "- prior vs uniform: lower on 0 of the 5 target rows (5 more without pairs, not judged); not: torque_integral "
    )
    runs = [r for r in runs if r[1] != "uniform"] + [(s, "uniform", False, False, {}) for s in range(4)]
    assert section_verdict(all_pairs(read_rows(_results(tmp_path, runs))))[0] == "reproduced"


def test_the_naturalness_section_is_in_the_report_with_its_plot(tmp_path):
    folder = _results(tmp_path / "bench", _hand_runs())
    out = build_report(tmp_path / "out", bench=folder, only=["naturalness"])
    text = (out / "report.md").read_text()
    title = "Naturalness: the prior's Plans against the interpolated path and uniform sampling"
    assert f"## {title}" in text and f"| {title} | not reproduced |" in text
    interp, uniform = markdown.tables(text)[1:]
    assert interp[0][:3] == ["measure", "values", "pairs"] and len(interp) == 2 + 2 * len(NATURALNESS_MEASURES)
    torque = next(r for r in interp if r[:2] == ["torque_integral", "planned"])
    assert torque[2] == "4" and torque[5] == "-1" and torque[7:] == ["3/4", "lower"]
    assert all(r[-1] == "no pairs: uniform planned no seed" for r in uniform[2:])
    assert "![paired relative differences, prior minus each sampler, per measure](fig_0_0.png)" in text
    assert (out / "fig_0_0.png").stat().st_size > 5000
    assert "- frames: no planned run has a Plan file in the folder; no frames." in text
    assert (out / "report.html").read_text().count("data:image/png;base64,") == 1


def _plans(*changes):
    return SimpleNamespace(steps=[SimpleNamespace(change=SimpleNamespace(kind=k, name=n)) for k, n in changes])


def test_the_pairs_split_by_whether_both_samplers_took_the_same_contact_sequence(tmp_path):
    """Seeds 0 and 1 the same sequence, 2 and 3 not: torque differences -1, -1 | -1, +5; peak |L|
    -1, -1 | +1, +1; still-limb travel (no pair at seed 0) -1 | -1, -1; arm travel 0, 0 | 0, 0."""
    rows = read_rows(_results(tmp_path, _hand_runs()))
    climb = SimpleNamespace(
        steps=[SimpleNamespace(change=SimpleNamespace(kind=k, name=n, target=t))
               for k, n, t in (("add", "right_hand", "rung 2"), ("remove", "right_foot", "ground"))]
    )  # fmt: skip
    seq = contact_sequence(climb)
    assert seq == (("add", "right_hand", "rung 2"), ("remove", "right_foot", "ground"))
    other = seq[::-1]
    sequences = {(("hand", s), "primitive"): seq for s in range(4)}
    sequences |= {(("hand", s), "interpolated"): seq if s < 2 else other for s in range(4)}
    line = sequence_split(rows, sequences, "interpolated")
    assert line == (
        "- contact sequences, prior vs interpolated: the same on 2 of the 4 seeds both planned; there the prior "
        "is lower on torque_integral 2/2, ang_mom_peak 2/2, still_limb_travel 1/1, joint_travel_arms 0/2, "
        "torque_per_metre 0/2; on the 2 others on torque_integral 1/2, ang_mom_peak 0/2, still_limb_travel 2/2, "
        "joint_travel_arms 0/2, torque_per_metre 0/2 (planned values; the verdict is on every pair)."
    )
    assert sequence_split(rows, {}, "interpolated") is None  # no Plan read: no line


def test_the_frames_show_the_first_common_step_that_moves_a_limb():
    a = _plans(("remove", "right_foot"), ("add", "right_foot"), ("remove", "left_foot"))
    b = _plans(("remove", "left_foot"), ("add", "right_foot"))
    assert frame_step({"primitive": a, "interpolated": b}) == 1
    assert frame_step({"primitive": a, "uniform": _plans(("remove", "right_foot"))}) == 0  # no common add
    assert frame_step({"primitive": a, "uniform": _plans(("add", "left_hand"))}) is None
    assert frame_step({"primitive": a}) == 1


@pytest.fixture(scope="module")
def planned_bench(tmp_path_factory):
    """A real bench folder: one short flat walk planned by the prior and by the interpolated path."""
    from natmo.bench.runner import run_suite
    from natmo.bench.suite import load_suite, suite_from_dict

    raw = yaml.safe_load(open(load_suite("tiny").path)) | {"seeds": 1, "samplers": ["primitive", "interpolated"]}
    out = tmp_path_factory.mktemp("natural")
    rows = run_suite(suite_from_dict(raw | {"name": "natural"}), out, workers=1, progress=False)
    assert all(r.success for r in rows), [r.error for r in rows]
    return out


def test_frames_of_the_same_step_from_each_plan(planned_bench):
    from PIL import Image

    from natmo.envs.render import rendering_available

    section = naturalness_section(planned_bench)
    line = re.compile(
        r"- frames: seed 0 of `natural`, step 2 \(add (right|left)_foot on ground\), each Plan's path sample nearest "
        r"the middle of the step, camera `track`; no Plan at this seed of uniform \(not run\)\."
    )
    assert any(line.fullmatch(text) for text in section.body), section.body
    ok, why = rendering_available()
    if not ok:
        pytest.skip(f"no headless rendering here: {why}")
    assert [c for c, _ in section.figures][1] == "the same step from each sampler's Plan"
    img = np.asarray(Image.open(io.BytesIO(section.figures[1][1])).convert("L"), float)
    assert img.shape[1] == 720  # two panels of 3.6 in at 100 dpi
    left, right = img[:, 30:350], img[:, 390:710]
    assert left.std() > 20 and right.std() > 20  # a scene drawn in each, not a blank panel
    assert np.abs(left - right).mean() > 0.5  # two different postures


def test_frames_without_rendering_are_said_and_the_section_goes_on(planned_bench, monkeypatch):
    import natmo.envs.render

    monkeypatch.setattr(natmo.envs.render, "rendering_available", lambda: (False, "no GL here"))
    section = naturalness_section(planned_bench)
    assert "- frames not rendered: rendering is unavailable here (no GL here)." in section.body
    assert [c for c, _ in section.figures] == ["paired relative differences, prior minus each sampler, per measure"]


def test_a_demo_folder_pairs_its_runs_alike(tmp_path):
    rows = read_rows(_results(tmp_path / "bench", _hand_runs()))
    (tmp_path / "demo").mkdir()  # summary.json holds the rows as numbers, booleans and null (NaN)
    doc = {"format": "natmo-demo", "runs": [r.to_dict() for r in rows]}
    (tmp_path / "demo" / "summary.json").write_bytes(json_bytes(doc))
    assert read_rows(tmp_path / "demo") == rows
    t = paired(read_rows(tmp_path / "demo"), "torque_integral", "interpolated")
    assert list(t.diff) == [-1.0, -1.0, -1.0, 5.0] and verdict(t) == "lower"
