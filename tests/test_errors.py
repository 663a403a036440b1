"""Bad input and failures (issue 12): one test per class of failure, none depending on timing.

Every test here fails before any planning or physics starts (planner calls are replaced by
functions that fail the test if reached), so outcomes do not depend on the machine's load.
"""

from __future__ import annotations

import json
import math
import os
import stat

import numpy as np
import pytest

from natmo import checks
from natmo.cli import main
from natmo.errors import ConfigError, InfeasibleError, LibraryError


def _run(capsys, *argv: str) -> tuple[int, str]:
    """natmo ARGV in process: (exit status, stderr)."""
    rc = main(list(argv))
    return rc, capsys.readouterr().err


def _no_planning(*args, **kwargs):
    raise AssertionError("planning started although an argument was bad")


@pytest.fixture()
def no_planning(monkeypatch):
    import natmo.planner

    monkeypatch.setattr(natmo.planner, "plan_sequence", _no_planning)


# -- the shared checks -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "check, value",
    [
        (checks.positive_float, 0),
        (checks.positive_float, -1.0),
        (checks.positive_float, math.nan),
        (checks.positive_float, math.inf),
        (checks.positive_float, "3"),
        (checks.positive_float, True),
        (checks.nonneg_float, -0.1),
        (checks.fraction, 1.0),
        (checks.positive_int, 0),
        (checks.positive_int, 2.0),
        (checks.nonneg_int, -1),
    ],
)
def test_checks_refuse_with_name_and_value(check, value):
    with pytest.raises(ConfigError, match=r"^--x: .*got"):
        check("--x", value)


def test_checks_accept_and_convert(tmp_path):
    assert checks.positive_float("t", 2) == 2.0 and isinstance(checks.positive_float("t", 2), float)
    assert checks.nonneg_int("seed", np.int64(3)) == 3
    assert checks.int_in("climb", 2, 1, 6) == 2
    assert checks.writable_dir("out", tmp_path / "a" / "b") == tmp_path / "a" / "b"
    assert not (tmp_path / "a").exists()  # checking creates nothing
    (tmp_path / "f").write_text("x")
    with pytest.raises(ConfigError, match="not a folder"):
        checks.writable_file("--out", tmp_path / "f" / "plan.json")
    with pytest.raises(ConfigError, match="exists and is not a folder"):
        checks.writable_dir("--out", tmp_path / "f")
    with pytest.raises(ConfigError, match="no such folder"):
        checks.existing_dir("--library", tmp_path / "nope")


# -- configuration errors are errors (non-zero exit), not result rows -------------------------------


def test_bench_missing_library_is_an_error_not_a_row(capsys, tmp_path, no_planning):
    out = tmp_path / "bench"
    missing = str(tmp_path / "nonexistent")
    rc, err = _run(capsys, "bench", "tiny", "--seeds", "1", "--library", missing, "--out", str(out))
    assert rc == 2 and "--library" in err and "nonexistent" in err
    assert not out.exists()
    # the API refuses it too, before any task
    from natmo.bench.runner import run_suite
    from natmo.bench.suite import load_suite

    with pytest.raises(ConfigError, match="library"):
        run_suite(load_suite("tiny"), out, library=tmp_path / "nonexistent", progress=False)
    assert not out.exists()


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"time_limit": 0}, "time_limit"),
        ({"total_time": math.nan}, "total_time"),
        ({"max_samples": 0}, "max_samples"),
        ({"seed": -1}, "seed"),
        ({"climb": 99}, "climb"),
        ({"samplers": ("nope",)}, "samplers"),
    ],
)
def test_demo_refuses_bad_config_before_any_work(tmp_path, kwargs, name):
    from natmo.bench.demo import run_demo

    out = tmp_path / "demo"
    with pytest.raises(ConfigError, match=rf"^{name}: "):
        run_demo(out=out, **kwargs)
    assert not out.exists()  # no report of ConfigError rows, no empty folder


def test_suite_family_checked_for_every_seed(tmp_path):
    from natmo.bench.suite import load_suite

    suite = tmp_path / "s.yaml"
    # uneven must stay below spacing/2 = 0.15; this family draws 0.04, 0.04, 0.23 for seeds 0, 1, 2
    suite.write_text(
        "format: 1\nterrain: ladder\nseeds: [0, 1, 2]\nfamily:\n  uneven: [0.0, 0.3]\nsamplers: [uniform]\n"
    )
    with pytest.raises(ConfigError, match=r"seed 2: the family draws an invalid terrain \(uneven="):
        load_suite(suite)
    suite.write_text("format: 1\nterrain: ladder\nseeds: 2\ntime_limit: .nan\n")
    with pytest.raises(ConfigError, match="time_limit"):
        load_suite(suite)


# -- no tracebacks reach CLI users: one line on stderr, non-zero exit -------------------------------


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["plan", "--seed", "-1"], "--seed"),
        (["demo", "--seed", "-1"], "--seed"),
        (["bench", "tiny", "--seeds", "0"], "--seeds"),
        (["validate", "/nonexistent/plan.json"], "no such file"),
    ],
)
def test_cli_errors_are_one_line(capsys, tmp_path, monkeypatch, no_planning, argv, needle):
    monkeypatch.chdir(tmp_path)
    rc, err = _run(capsys, *argv)
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("natmo: error: ") and needle in err
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []  # no header-only results.csv, no empty folders


def test_terrain_not_utf8(capsys, tmp_path, no_planning):
    bad = tmp_path / "t.yaml"
    bad.write_bytes(b"format: 1\ntype: flat\n\xff\xfe: 1\n")
    from natmo.planner import load_terrain

    with pytest.raises(ConfigError, match="not UTF-8"):
        load_terrain(bad)
    rc, err = _run(capsys, "plan", "--terrain", str(bad))
    assert rc == 2 and str(bad) in err and "not UTF-8" in err


def test_unwritable_out_refused_before_planning(capsys, tmp_path, no_planning):
    (tmp_path / "file").write_text("not a folder")
    rc, err = _run(capsys, "plan", "--terrain", "flat", "--out", str(tmp_path / "file" / "plan.json"))
    assert rc == 2 and "--out" in err  # _no_planning was not reached


def test_interrupt_and_unexpected_errors(capsys, monkeypatch):
    import natmo.cli

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(natmo.cli, "_cmd_robot", interrupted)
    rc, err = _run(capsys, "robot")
    assert rc == 130 and err == "natmo: interrupted\n"

    def broken(args):
        raise RuntimeError("boom\nsecond line")

    monkeypatch.setattr(natmo.cli, "_cmd_robot", broken)
    monkeypatch.delenv("NATMO_TRACEBACK", raising=False)
    rc, err = _run(capsys, "robot")
    assert rc == 2 and err.count("\n") == 1 and "RuntimeError: boom second line" in err


def test_partial_plan_written_as_such(capsys, tmp_path, monkeypatch, robot):
    import natmo.planner
    from natmo.envs.plans import foot_step_plan
    from natmo.planner import load_terrain

    from natmo.world.plan import Plan

    done = foot_step_plan(robot, load_terrain("flat"))

    def fails_after_steps(terrain, **kwargs):
        err = InfeasibleError("no contact sequence found (test)")
        err.plan = Plan(done.robot_hash, terrain.to_dict(), done.steps[:1], "uniform", 0)
        raise err

    monkeypatch.setattr(natmo.planner, "plan_sequence", fails_after_steps)
    out = tmp_path / "p.json"
    rc, err = _run(capsys, "plan", "--terrain", "flat", "--out", str(out))
    assert rc == 2 and "InfeasibleError" not in err and "no contact sequence" in err
    assert not out.exists()
    partial = Plan.load(tmp_path / "p.partial.json", robot=robot)
    assert len(partial.steps) == 1 and partial.stats.partial is True and partial.stats.success is False


# -- values accepted silently ------------------------------------------------------------------------


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["plan", "--total-time", "nan"], "--total-time: must be a finite number, got nan"),
        (["plan", "--total-time", "0"], "--total-time: must be a number > 0"),
        (["plan", "--max-samples", "0"], "--max-samples: must be an integer >= 1, got 0"),
        (["plan", "--time-limit", "inf"], "--time-limit"),
        (["bench", "tiny", "--seeds", "-1"], "--seeds: must be an integer >= 1, got -1"),
        (["example-plan", "stand", "o.json", "--seed", "-1"], "--seed: must be an integer >= 0, got -1"),
    ],
)
def test_values_refused_not_accepted(capsys, tmp_path, monkeypatch, no_planning, argv, needle):
    monkeypatch.chdir(tmp_path)
    rc, err = _run(capsys, *argv)
    assert rc == 2 and needle in err


@pytest.fixture()
def plan_file(tmp_path, robot):
    from natmo.envs.plans import foot_step_plan
    from natmo.planner import load_terrain

    path = tmp_path / "step.plan.json"
    foot_step_plan(robot, load_terrain("flat")).save(path)
    return path


def _edit(path, fn):
    doc = json.loads(path.read_text())
    fn(doc)
    path.write_text(json.dumps(doc))


def test_plan_times_shorter_than_path(plan_file, robot):
    from natmo.planner.verify import verify_plan

    from natmo.world.plan import Plan

    plan = Plan.load(plan_file, robot=robot)
    plan.steps[0].times = plan.steps[0].times[:-3]
    problems = verify_plan(plan, robot)
    assert problems and "times for" in problems[0]
    _edit(plan_file, lambda d: d["steps"][0].update(times=d["steps"][0]["times"][:-3]))
    with pytest.raises(LibraryError, match=r"step 0: \d+ times for \d+ path configurations"):
        Plan.load(plan_file, robot=robot)


def test_plan_unknown_contact(plan_file, robot):
    from natmo.envs.validation import validate
    from natmo.planner.verify import verify_plan

    from natmo.world.plan import Plan

    plan = Plan.load(plan_file, robot=robot)
    plan.steps[0].contacts["left_fot"] = plan.steps[0].contacts.pop("left_foot")
    assert "unknown contact name(s) ['left_fot']" in verify_plan(plan, robot)[0]
    with pytest.raises(ConfigError, match="left_fot"):
        validate(plan, robot=robot, print_report=False)

    def rename(d):
        c = d["steps"][0]["contacts"]
        c["left_fot"] = c.pop("left_foot")

    _edit(plan_file, rename)
    with pytest.raises(LibraryError, match="unknown contact name"):
        Plan.load(plan_file, robot=robot)


def test_plan_fingerprint_recomputed(plan_file, robot):
    from natmo.world.plan import Plan

    _edit(plan_file, lambda d: d["terrain"]["source"]["ground"].update(friction=0.1))
    with pytest.raises(LibraryError, match="does not match the stored terrain"):
        Plan.load(plan_file, robot=robot)


# -- file permissions ------------------------------------------------------------------------------


@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_atomic_writes_follow_the_umask(tmp_path, mask, mode):
    from natmo.io import atomic_write_bytes

    old = os.umask(mask)
    try:
        path = atomic_write_bytes(tmp_path / "f.json", b"{}")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == mode


# -- no empty output folders -----------------------------------------------------------------------


def test_output_dir_removed_when_nothing_written(tmp_path):
    out = tmp_path / "a" / "results"
    with pytest.raises(KeyboardInterrupt), checks.output_dir(out):
        (out / "logs").mkdir()
        raise KeyboardInterrupt
    assert not (tmp_path / "a").exists()
    with pytest.raises(RuntimeError), checks.output_dir(out):
        (out / "plan.json").write_text("{}")
        raise RuntimeError
    assert (out / "plan.json").is_file()  # a partial result is kept


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"total_time": float("nan")}, "total_time"),
        ({"total_time": 0.0}, "total_time"),
        ({"seed": -1}, "seed"),
        ({"library": "/nonexistent/natmo-library"}, "library"),
    ],
)
def test_plan_sequence_refuses_bad_arguments_before_planning(kwargs, name):
    from natmo.planner import load_terrain, plan_sequence

    with pytest.raises(ConfigError, match=name):
        plan_sequence(load_terrain("flat"), **kwargs)


def test_plan_sequence_refuses_a_zero_sample_budget():
    from natmo.planner import PlannerOptions, load_terrain, plan_sequence

    with pytest.raises(ConfigError, match="max_samples"):
        plan_sequence(load_terrain("flat"), sampler="uniform", options=PlannerOptions(max_samples=0))
