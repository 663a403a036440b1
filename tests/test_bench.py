"""The benchmark runner on a tiny suite, and bad suites refused before any run."""

from __future__ import annotations

import csv
import math
import sqlite3
from dataclasses import replace

import pytest
import yaml

from natmo.bench.runner import _guarded, run_suite
from natmo.bench.suite import BenchTask, load_suite, suite_from_dict
from natmo.errors import ConfigError
from natmo.metrics import ResultRow, read_csv


@pytest.fixture(scope="module")
def tiny_results(tmp_path_factory):
    suite = load_suite("tiny")
    out = tmp_path_factory.mktemp("bench")
    rows = run_suite(suite, out, workers=1, progress=False)
    return suite, out, rows


def test_tiny_suite_writes_every_output(tiny_results):
    suite, out, rows = tiny_results
    assert len(rows) == len(suite.seeds) * len(suite.samplers) == 4
    assert all(r.success for r in rows), [r.error for r in rows]
    with open(out / "results.csv") as f:
        table = list(csv.DictReader(f))
    assert [(r["seed"], r["sampler"]) for r in table] == [
        ("0", "primitive"),
        ("0", "uniform"),
        ("1", "primitive"),
        ("1", "uniform"),
    ]
    assert all(float(r["joint_travel_legs"]) > 0 for r in table)
    # uniform sampling draws; the prior may find its primitive's path valid as it is (0 samples)
    assert all(float(r["samples"]) >= 1 for r in table if r["sampler"] == "uniform")
    db = sqlite3.connect(out / "ompl.db")
    planners = {name for (name,) in db.execute("SELECT name FROM plannerConfigs")}
    n_runs = db.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
    db.close()
    assert {"natmo_primitive", "natmo_uniform"} <= planners and n_runs >= sum(r.steps for r in rows)
    summary = (out / "summary.md").read_text()
    assert "| primitive | 2/2 |" in summary and "| uniform | 2/2 |" in summary and "RL baseline" in summary
    assert "## Prior vs uniform" in summary
    assert (out / "planning.png").stat().st_size > 1000 and (out / "motion.png").stat().st_size > 1000
    assert len(list((out / "plans").glob("*.plan.json"))) == 4


def test_the_tiny_suite_rows_are_typed_and_read_back_exactly(tiny_results):
    suite, out, rows = tiny_results
    assert all(isinstance(r, ResultRow) for r in rows)
    for r in rows:
        assert type(r.seed) is int and r.success is True and r.validated is None  # the suite does not validate
        assert type(r.samples) is int and type(r.steps) is int and type(r.nodes) is int
        assert type(r.time_s) is float and type(r.torque_integral) is float and r.torque_integral > 0
        assert math.isnan(r.torque_integral_executed) and r.error is None and r.video is None
        assert r.plan == f"plans/tiny_{r.sampler}_{r.seed:03d}.plan.json"
    assert read_csv(out / "results.csv") == rows  # the file holds the rows exactly


def test_rows_do_not_depend_on_the_number_of_workers(tiny_results, tmp_path):
    suite, _, rows = tiny_results
    rows2 = run_suite(suite, tmp_path, workers=2, progress=False)
    for a, b in zip(rows, rows2, strict=True):
        for key in ("seed", "sampler", "success", "samples", "steps", "joint_travel_arms", "torque_integral"):
            assert getattr(a, key) == pytest.approx(getattr(b, key)), key


def test_a_failing_or_crashing_run_is_recorded_and_the_suite_goes_on(tmp_path):
    task = load_suite("tiny").tasks()[0]
    assert isinstance(task, BenchTask) and (task.suite, task.seed, task.sampler) == ("tiny", 0, "primitive")
    task = replace(task, out=str(tmp_path), library=None)
    failed = _guarded(replace(task, time_limit=-1.0))
    assert failed.success is False and "time_limit" in failed.error and failed.samples is None
    crashed = _guarded(replace(task, terrain=42))
    assert crashed.success is False and crashed.error.startswith("crash:") and math.isnan(crashed.time_s)


def _raw(**changes):
    raw = yaml.safe_load(open(load_suite("tiny").path))
    raw.update(changes)
    return raw


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"samplers": ["primitive", "rrt*"]}, r"^suite: samplers\[1\]: must be one of \[.*\], got 'rrt\*'$"),
        ({"metrics": ["samples", "beauty"]}, r"^suite: metrics\[1\]: must be one of \[.*\], got 'beauty'$"),
        ({"family": {"rungs": [1, 2]}}, r"^suite: family.rungs: not a flat parameter; .*, got \[1, 2\]$"),
        ({"family": {"distance": [2.0, 1.0]}}, r"^suite: family.distance: must be \[low, high\] .*, got \[2.0, 1.0\]$"),
        ({"family": {"distance": [0.5, "far"]}}, r"^suite: family.distance\[1\]: must be a finite number, got 'far'$"),
        ({"seeds": 0}, r"^suite: seeds: must be an integer >= 1, got 0$"),
        ({"seeds": [0, -1]}, r"^suite: seeds\[1\]: must be an integer >= 0, got -1$"),
        ({"time_limit": 0}, r"^suite: time_limit: must be a number > 0, got 0$"),
        ({"max_samples": 1.5}, r"^suite: max_samples: must be an integer >= 1, got 1.5$"),
        ({"validate": "yes"}, r"^suite: validate: must be true or false, got 'yes'$"),
        ({"colour": "red"}, r"^suite: colour: unknown key; allowed keys: \[.*\], got 'red'$"),
        ({"terrain": "moon"}, r"unknown terrain 'moon'"),
    ],
)
def test_bad_suites_fail_at_once_naming_the_culprit(changes, message):
    with pytest.raises(ConfigError, match=message):
        suite_from_dict(_raw(**changes))


def test_every_family_draws_its_keys_where_its_kind_reads_them():
    """Whole-number keys are integers of their range, each value drawn; a flat family's
    ``random_obstacles`` goes to the document's top level; the stairs' keys to ``stairs``."""
    stairs = load_suite("stairs")
    counts = [stairs.terrain_config(seed)["stairs"]["count"] for seed in stairs.seeds]
    assert all(isinstance(c, int) and 3 <= c <= 8 for c in counts) and len(set(counts)) >= 4
    rails = {stairs.terrain_config(seed)["stairs"]["handrails"] for seed in stairs.seeds}
    assert rails == {0, 1}
    walk = load_suite("walk")
    boxes = [walk.terrain_config(seed)["random_obstacles"] for seed in walk.seeds]
    assert set(boxes) == {0, 1} and 5 <= sum(boxes) <= 15  # about half of the walks have a box
    assert all(-3.0 <= walk.terrain_config(seed)["goal"]["y"] <= 3.0 for seed in walk.seeds)
    six = load_suite("ladder-6")
    assert {six.terrain_config(seed)["ladder"]["rungs"] for seed in six.seeds} == {6}


def test_a_whole_number_family_range_must_hold_an_integer():
    raw = _raw(terrain="stairs", family={"count": [3.2, 3.8]})
    with pytest.raises(ConfigError, match=r"^suite: family.count: a whole-number parameter: the range holds no"):
        suite_from_dict(raw)


def test_unknown_and_malformed_suite_files(tmp_path):
    with pytest.raises(ConfigError, match="unknown suite 'huge'"):
        load_suite("huge")
    bad = tmp_path / "bad.yaml"
    bad.write_text("format: [1\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_suite(bad)


def test_the_held_out_ladder_suite_is_ladder_priors_on_other_ladders():
    """``ladder-heldout`` runs what ``ladder-priors`` runs (samplers, budgets, validation, family) on
    20 ladders none of which is one of ``ladder-priors``'."""
    from natmo.planner import load_terrain

    held, shipped = load_suite("ladder-heldout"), load_suite("ladder-priors")
    assert len(held.seeds) == 20 and not set(held.seeds) & set(shipped.seeds)
    first, other = held.tasks()[0], shipped.tasks()[0]
    assert (first.time_limit, first.total_time, first.max_samples, first.validate) == (
        other.time_limit,
        other.total_time,
        other.max_samples,
        other.validate,
    )
    assert {t.sampler for t in held.tasks()} == {t.sampler for t in shipped.tasks()}

    def prints(suite):
        return {load_terrain(suite.terrain_config(s), seed=s).fingerprint for s in suite.seeds}

    assert len(prints(held) | prints(shipped)) == 40
