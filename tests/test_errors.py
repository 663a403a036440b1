"""Bad input and failures (issue 12): one test per class of failure, none depending on timing.

Every test here fails before any planning or physics starts (planner calls are replaced by
functions that fail the test if reached), so outcomes do not depend on the machine's load.
"""

from __future__ import annotations

import json
import math
import os
import signal
import stat
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from natmo import checks
from natmo.cli import main
from natmo.envs.config import SimulatorConfig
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


# -- issue 19: failures that name their cause ------------------------------------------------------


@pytest.fixture()
def no_rebuild(monkeypatch):
    """A primitive build fails the test: an explicit library is never rebuilt in place."""
    import natmo.primitives.library as library

    def rebuilt(*args, **kwargs):
        raise AssertionError("an explicit --library was rebuilt")

    monkeypatch.setattr(library, "build_primitive", rebuilt)


@pytest.mark.parametrize("damage", ["truncated", "stale"])
def test_plan_refuses_a_bad_explicit_library(capsys, tmp_path, robot, no_rebuild, damage):
    from natmo.io import write_versioned_json
    from natmo.planner import load_terrain, plan_sequence
    from natmo.primitives.library import PRIMITIVE_FORMAT, PRIMITIVE_VERSION

    lib = tmp_path / "lib"
    path = lib / "walk_step_left.json"
    write_versioned_json(path, fmt=PRIMITIVE_FORMAT, version=PRIMITIVE_VERSION, robot_hash=robot.model_hash, body={})
    if damage == "truncated":
        path.write_bytes(path.read_bytes()[:-7])
        needle = "corrupt or truncated"
    else:
        doc = json.loads(path.read_text())
        doc["robot_hash"] = "0123456789abcdef"  # the model hash edited: made for another robot
        path.write_text(json.dumps(doc))
        needle = "made for robot model '0123456789abcdef'"
    before = path.read_bytes()
    out = tmp_path / "p.json"
    rc, err = _run(capsys, "plan", "--terrain", "flat", "--library", str(lib), "--out", str(out))
    assert rc == 2 and err.count("\n") == 1 and str(path) in err and needle in err and "unexpected" not in err
    assert path.read_bytes() == before and not out.exists()  # refused, not rebuilt in place
    with pytest.raises(LibraryError, match=needle):
        plan_sequence(load_terrain("flat"), robot=robot, library=lib)
    (lib / "walk_step_left.json").unlink()
    with pytest.raises(LibraryError, match="no primitive file"):  # an empty folder is no library either
        plan_sequence(load_terrain("flat"), robot=robot, library=lib)


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["plan", "--terrain", "flat", "--climb", "99"], "--climb: only for a ladder terrain; 'flat' is a flat"),
        (["plan", "--terrain", "flat", "--climb", "1"], "--climb: only for a ladder terrain"),
        (["plan", "--terrain", "ladder", "--climb", "9"], "--climb: must be an integer in [1, 8], got 9"),
    ],
)
def test_plan_climb_only_on_a_ladder_and_within_its_rungs(capsys, tmp_path, monkeypatch, no_planning, argv, needle):
    monkeypatch.chdir(tmp_path)
    rc, err = _run(capsys, *argv)
    assert rc == 2 and needle in err
    assert list(tmp_path.iterdir()) == []


def test_validate_seed_needs_a_terrain(capsys, plan_file, monkeypatch):
    import natmo.envs.validation

    def no_validation(*args, **kwargs):
        raise AssertionError("validation started although an argument was bad")

    monkeypatch.setattr(natmo.envs.validation, "validate", no_validation)
    rc, err = _run(capsys, "validate", str(plan_file), "--seed", "3")
    assert rc == 2 and "--seed: only with --terrain" in err and "got --seed 3" in err


def test_env_refuses_an_unknown_camera_at_construction():
    import gymnasium

    import natmo.envs  # noqa: F401  (registers the environments)

    with pytest.raises(ConfigError, match=r"camera: unknown camera 'nosuchcam'; the scene has \['side', 'oblique'"):
        # no render() needed to find out
        gymnasium.make("natmo/LadderClimb-v0", simulator=SimulatorConfig(camera="nosuchcam"))
    env = gymnasium.make("natmo/LadderClimb-v0", simulator=SimulatorConfig(camera="track"))
    assert env.unwrapped.camera == "track"
    env.close()


def test_plan_step_too_long_refused_before_allocating(capsys, plan_file, robot):
    from natmo.envs.timing import retime
    from natmo.envs.validation import validate
    from natmo.world.plan import MAX_STEP_SECONDS, Plan

    plan = Plan.load(plan_file, robot=robot)
    plan.steps[0].times = plan.steps[0].times.copy()
    plan.steps[0].times[-1] = 1e9
    with pytest.raises(ConfigError, match=r"step 0: lasts 1e\+09 s"):
        validate(plan, robot=robot, print_report=False)
    with pytest.raises(ConfigError, match=r"step 0: lasts 1e\+09 s"):
        retime(plan, robot)

    def stretch(d):
        d["steps"][0]["times"][-1] = 1e9

    _edit(plan_file, stretch)
    with pytest.raises(LibraryError, match=rf"step 0: lasts 1e\+09 s .*at most {MAX_STEP_SECONDS:g} s"):
        Plan.load(plan_file, robot=robot)
    for argv in (["validate", str(plan_file)], ["retime", str(plan_file)]):
        rc, err = _run(capsys, *argv)
        assert rc == 2 and "step 0: lasts 1e+09 s" in err and "MemoryError" not in err


def test_ladder_rungs_bounded_in_the_schema(capsys, tmp_path, no_planning):
    import yaml

    from natmo.planner import load_terrain
    from natmo.world.terrain import MAX_RUNGS, builtin_terrain

    raw = yaml.safe_load(builtin_terrain("ladder").read_text())
    raw["ladder"]["rungs"] = 100000
    path = tmp_path / "tall.yaml"
    path.write_text(yaml.safe_dump(raw))
    needle = f"tall.yaml: ladder.rungs: must be an integer in [1, {MAX_RUNGS}], got 100000"
    with pytest.raises(ConfigError) as info:
        load_terrain(path)
    assert needle in str(info.value)
    rc, err = _run(capsys, "plan", "--terrain", str(path))
    assert rc == 2 and needle in err
    raw["ladder"]["rungs"] = MAX_RUNGS
    path.write_text(yaml.safe_dump(raw))
    assert len(load_terrain(path, seed=0).ladder.rungs) == MAX_RUNGS  # the bound itself is a ladder


def test_robot_yaml_frame_typo_names_file_and_key(tmp_path):
    import yaml

    from natmo.robot import Robot
    from natmo.robot.config import resolve_robot_config

    shipped = resolve_robot_config("hrp2")
    raw = yaml.safe_load(shipped.read_text())
    raw["model"] = str(shipped.parent / raw["model"])
    raw["contacts"]["left_foot"]["frame"] = "l_sloe"
    path = tmp_path / "typo.yaml"
    path.write_text(yaml.safe_dump(raw))
    key = r"contacts\.left_foot\.frame"
    with pytest.raises(ConfigError, match=rf"^{path}: {key}: no such site .*'l_sole'.*got 'l_sloe'$"):
        Robot.load(path)
    raw["contacts"]["left_foot"]["frame"] = "l_sole"
    raw["contacts"]["left_foot"]["corners"][2] = "l_sole_cornr"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError, match=rf"^{path}: contacts\.left_foot\.corners\[2\]: .*got 'l_sole_cornr'$"):
        Robot.load(path)


def test_shipped_names_not_hidden_by_the_working_directory(tmp_path, monkeypatch):
    from natmo.bench.suite import load_suite
    from natmo.robot.config import resolve_robot_config
    from natmo.world.terrain import builtin_terrain, load_terrain

    monkeypatch.chdir(tmp_path)
    for name in ("flat", "ladder", "hrp2", "tiny"):
        (tmp_path / name).mkdir()
    (tmp_path / "ladder" / "x").write_text("a folder, not a terrain")
    assert load_terrain("flat").fingerprint == load_terrain(builtin_terrain("flat")).fingerprint
    assert load_terrain("ladder", seed=3).fingerprint == load_terrain(builtin_terrain("ladder"), seed=3).fingerprint
    assert resolve_robot_config("hrp2").parent.name == "robot"
    assert load_suite("tiny").path.parent.name == "bench"
    with pytest.raises(ConfigError, match=r"flat: terrain config file not found"):  # clearly a path: a path
        load_terrain("./flat")
    (tmp_path / "mine").write_text("format: 1\ntype: flat\ngoal:\n  distance: 1.0\n")
    with pytest.raises(ConfigError, match=r"unknown terrain 'mine'.*for the file 'mine' here, write ./mine"):
        load_terrain("mine")
    assert load_terrain("./mine").kind == "flat"


def test_json_files_are_strict_json(plan_file, robot):
    from natmo.io import json_bytes
    from natmo.world.plan import Plan

    def no_bare_constants(name):
        raise AssertionError(f"bare {name} in a JSON file")

    plan = Plan.load(plan_file, robot=robot)
    assert any(math.isnan(s.stats.sampler_spread) for s in plan.steps)  # the case of the issue
    path = plan.save(plan_file)
    json.loads(path.read_text(), parse_constant=no_bare_constants)  # a strict parser accepts it
    again = Plan.load(path, robot=robot)
    assert [math.isnan(s.stats.sampler_spread) for s in again.steps] == [
        math.isnan(s.stats.sampler_spread) for s in plan.steps
    ]
    assert json_bytes({"a": math.nan, "b": np.array([1.0, math.inf]), "c": np.float64("nan")}) == (
        b'{"a": null, "b": [1.0, null], "c": null}'
    )


def test_ladder_reach_names_the_bad_entry_of_its_own_action():
    import gymnasium

    import natmo.rl  # noqa: F401  (registers natmo/LadderReach-v0)
    from natmo.errors import ConfigurationError

    env = gymnasium.make("natmo/LadderReach-v0")
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    assert action.shape == (9,)
    action[8] = np.nan
    with pytest.raises(ConfigurationError, match=r"non-finite entries at indices \[8\]"):
        env.step(action)
    env.close()


def _bench_folder(tmp_path, *, prior_ok: int, uniform_ok: int, n: int = 6):
    """A bench results folder (results.csv as `natmo bench` writes it) with these successes per sampler."""
    from natmo.metrics import ResultRow, write_csv

    rows = [
        ResultRow(suite="ladder", seed=seed, sampler=sampler, success=seed < good)
        for sampler, good in (("primitive", prior_ok), ("uniform", uniform_ok))
        for seed in range(n)
    ]
    planned = {"joint_travel_arms": 3.0, "joint_travel_legs": 5.0}
    rows = [
        replace(r, samples=100 + r.seed, **planned) if r.success else replace(r, error="no contact sequence found")
        for r in rows
    ]
    write_csv(tmp_path / "bench" / "results.csv", rows)
    return tmp_path / "bench"


def test_report_creates_no_folder_when_refused(capsys, tmp_path):
    from natmo.bench.report import build_report

    out = tmp_path / "report"
    rc, err = _run(capsys, "report", "--out", str(out), "--bench", str(tmp_path))
    assert rc == 2 and "not a natmo bench folder" in err
    assert not out.exists()
    with pytest.raises(ConfigError, match="unknown report section"):
        build_report(out, only=["poetry"])
    with pytest.raises(ConfigError, match="unknown robot"):
        build_report(out, robot="hrp3", only=["arm"])
    assert not out.exists()
    (tmp_path / "file").write_text("x")
    with pytest.raises(ConfigError, match="exists and is not a folder"):
        build_report(tmp_path / "file", only=["arm"])  # checked before the sections are computed


def _assert_tables_well_formed(text: str, where: str) -> int:
    from natmo.bench.markdown import tables

    found = tables(text)
    for rows in found:
        widths = [len(r) for r in rows]
        assert set(widths) == {widths[0]}, f"{where}: a table with rows of {widths} cells: {rows[0]}"
        assert set(rows[1]) == {"---"}, f"{where}: no delimiter row under {rows[0]}"
    return len(found)


def test_markdown_tables_have_as_many_cells_as_their_header(tmp_path, robot):
    from natmo.bench.demo import _write_report
    from natmo.bench.markdown import split_row
    from natmo.bench.report import build_report
    from natmo.bench.runner import summarize
    from natmo.bench.suite import load_suite
    from natmo.metrics import ResultRow
    from natmo.primitives.library import PrimitiveLibrary

    row = ResultRow(suite="ladder", seed=3, sampler="primitive", success=True, time_s=2.5, samples=26, steps=18)
    row = replace(row, joint_travel_arms=5.9, joint_travel_legs=9.1, joint_travel_torso=0.4, validated=True)
    row = replace(row, torque_integral=3.2e5, ang_mom_peak=1.98)
    failed = ResultRow(suite="flat", seed=3, sampler="uniform", error="InfeasibleError: a | in a message")
    demo = tmp_path / "demo"
    demo.mkdir()
    _write_report(demo, [row, failed], seed=3, total=10.0, library=PrimitiveLibrary(tmp_path, robot), statuses={})
    summary = (demo / "summary.md").read_text()
    assert _assert_tables_well_formed(summary, "demo summary.md") == 1
    assert "peak \\|L\\|" in summary and "peak |L|" in split_row(summary.splitlines()[4])

    bench = summarize(load_suite("tiny"), [row, failed])
    assert _assert_tables_well_formed(bench, "bench summary.md") == 1

    folder = _bench_folder(tmp_path, prior_ok=6, uniform_ok=0)
    out = build_report(tmp_path / "report", bench=folder, only=["arm", "table1", "walking", "planner"])
    text = (out / "report.md").read_text()
    assert _assert_tables_well_formed(text, "report.md") >= 4  # verdicts, Table I, walking, planner
    assert "| \\|L\\| peak |" in text
    page = (out / "report.html").read_text()
    assert "<td>|L| peak</td>" in page  # the HTML reads the escaped cell back as one cell


@pytest.mark.parametrize(
    "prior_ok, uniform_ok, verdict, says",
    [
        (6, 0, "reproduced", ["the prior solved 6 of 6, uniform sampling 0 of 6", "uniform sampling solved none"]),
        (0, 0, "not reproduced", ["the prior solved 0 of 6, uniform sampling 0 of 6", "nor did uniform sampling"]),
        (0, 3, "not reproduced", ["the prior solved 0 of 6, uniform sampling 3 of 6"]),
        (6, 6, "not reproduced", ["uniform / prior = 1.0 (target >= 10"]),
    ],
)
def test_planner_verdict_says_what_happened(tmp_path, prior_ok, uniform_ok, verdict, says):
    from natmo.bench.report import planner_section

    section = planner_section(_bench_folder(tmp_path, prior_ok=prior_ok, uniform_ok=uniform_ok))
    text = "\n".join(section.body)
    assert section.verdict == verdict
    assert "nan" not in text.lower()
    for needle in says:
        assert needle in text


def _interrupting_task(task: dict) -> None:
    """Task 0 interrupts the parent once task 1 is writing; task 1 rewrites one file atomically. Both
    are long (bounded, so that without a stop they end) and leave a ``done`` file if never stopped."""
    from natmo.io import atomic_write_bytes

    folder = Path(task["folder"])
    (folder / f"worker{task['i']}.pid").write_text(str(os.getpid()))
    if task["i"] == 0:
        while not (folder / "data.json").exists():
            time.sleep(0.01)
        os.kill(task["parent"], signal.SIGINT)  # as Ctrl-C would, while task 1 is mid-run
        for _ in range(300):
            time.sleep(0.1)
    else:
        data = json.dumps(list(range(50_000))).encode()
        for _ in range(300):
            atomic_write_bytes(folder / "data.json", data)
            time.sleep(0.1)
    (folder / f"done{task['i']}").write_text("not stopped")


def _ctrl_c_heard() -> None:
    """SIGINT as a terminal's Ctrl-C: a shell starts background jobs (CI run with ``&``) with SIGINT
    ignored, and Python then keeps it ignored; these tests send it, so they restore its default."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_interrupt_stops_the_workers_quietly(tmp_path):
    from natmo.parallel import run_tasks

    tasks = [{"i": i, "folder": str(tmp_path), "parent": os.getpid()} for i in range(2)]
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)  # heard even if started ignored
    try:
        with pytest.raises(KeyboardInterrupt):
            run_tasks(_interrupting_task, tasks, workers=2, progress=False)
    finally:
        signal.signal(signal.SIGINT, previous)
    for i in range(2):  # both workers are gone when the interrupt reaches the caller
        pid = int((tmp_path / f"worker{i}.pid").read_text())
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
    # stopped, not run to their end; and no temporary file of an interrupted atomic write left over
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data.json", "worker0.pid", "worker1.pid"]
    assert json.loads((tmp_path / "data.json").read_text()) == list(range(50_000))  # whole, not half-written


def test_ctrl_c_in_bench_ends_quietly_and_leaves_nothing(tmp_path):
    # a 3 m flat course: the interpolated prior plans it in seconds and writes its Plan and log while
    # uniform sampling, with budgets that do not bind, is still at it: then Ctrl-C
    suite = tmp_path / "halfway.yaml"
    suite.write_text(
        "format: 1\nterrain: flat\nseeds: 1\nfamily:\n  distance: [3.0, 3.5]\nsamplers: [interpolated, uniform]\n"
        "time_limit: 1.0e+6\ntotal_time: 1.0e+7\nmax_samples: 100000000\nvalidate: false\n"
    )
    out, err_file = tmp_path / "results", tmp_path / "stderr.txt"
    argv = [sys.executable, "-m", "natmo.cli", "bench", str(suite), "--workers", "2", "--out", str(out)]
    with open(err_file, "w") as err:
        proc = subprocess.Popen(
            argv,
            stdout=subprocess.DEVNULL,
            stderr=err,
            cwd=tmp_path,
            start_new_session=True,
            preexec_fn=_ctrl_c_heard,  # a run started in the background inherits SIGINT ignored
        )
    try:
        while not list(out.glob("plans/*.json")) and proc.poll() is None:
            time.sleep(0.05)
        assert proc.poll() is None, err_file.read_text()  # one run written, the other still planning
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: the whole process group, workers included
        rc = proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    text = err_file.read_text()
    assert rc == 130, text
    assert text.rstrip("\n").splitlines()[-1] == "natmo: interrupted" and "Traceback" not in text, text
    assert not out.exists()  # the new results folder is removed with what the run wrote: no half of it
    assert sorted(p.name for p in tmp_path.iterdir()) == ["halfway.yaml", "stderr.txt"]


def test_validate_refuses_an_unknown_camera_before_running(plan_file, robot, tmp_path):
    from natmo.envs.validation import validate

    video = tmp_path / "v.mp4"
    with pytest.raises(ConfigError, match=r"validate: camera: must be one of \['side', .*got 'nosuchcam'"):
        validate(plan_file, robot=robot, video=video, camera="nosuchcam", print_report=False)
    assert not video.exists()  # refused, not a run without its video
