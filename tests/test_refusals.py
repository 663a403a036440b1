"""The last bad-input holes (issue 34): unbounded YAML, configurations that cannot run, types at the
env edges, file modes. One test per case, each running the real code; none depends on timing.
(SIGTERM: ``tests/test_signals.py``.)"""

from __future__ import annotations

import importlib.util
import os
import stat
from pathlib import Path

import numpy as np
import pytest

from natmo.cli import main
from natmo.errors import ConfigError, ConfigurationError
from natmo.io import MAX_YAML_BYTES, MAX_YAML_DEPTH, AtomicWrite, atomic_write_bytes, read_yaml

HAVE_SB3 = importlib.util.find_spec("stable_baselines3") is not None


def _run(capsys, *argv: str) -> tuple[int, str]:
    """natmo ARGV in process: (exit status, stderr)."""
    rc = main(list(argv))
    return rc, capsys.readouterr().err


def _not_reached(*args, **kwargs):
    raise AssertionError("work started although the configuration cannot run")


@pytest.fixture()
def no_work(monkeypatch):
    """Planning and the demo's library build fail the test if reached (a refusal must come first)."""
    import natmo.bench.demo
    import natmo.planner

    monkeypatch.setattr(natmo.planner, "plan_sequence", _not_reached)
    monkeypatch.setattr(natmo.bench.demo, "build_library", _not_reached)


def _nested(depth: int) -> str:
    return "a: " + "[" * depth + "]" * depth + "\n"


def _modes(folder: Path) -> dict[str, int]:
    return {str(p.relative_to(folder)): stat.S_IMODE(p.stat().st_mode) for p in folder.rglob("*") if p.is_file()}


@pytest.fixture()
def umask_002():
    """umask 002 (group-writable files: 0o664), so that neither 0o600 nor a hard-coded 0o644 passes."""
    old = os.umask(0o002)
    try:
        yield 0o664
    finally:
        os.umask(old)


# -- YAML: bounded depth and size, parsed once --------------------------------------------------------


def test_yaml_nested_100000_deep_is_refused_naming_the_file(capsys, tmp_path, no_work):
    suite = tmp_path / "deep.yaml"
    suite.write_text(_nested(100_000))
    rc, err = _run(capsys, "bench", str(suite), "--out", str(tmp_path / "res"))
    assert rc == 2 and err.count("\n") == 1, err
    assert f"{suite}: suite file is nested deeper than {MAX_YAML_DEPTH} levels" in err, err
    assert "RecursionError" not in err and not (tmp_path / "res").exists()


def test_yaml_depth_bound_holds_within_libyaml_and_without_it(tmp_path, monkeypatch):
    import yaml

    path = tmp_path / "t.yaml"
    path.write_text(_nested(MAX_YAML_DEPTH - 1))  # the mapping is one level: exactly the bound
    assert read_yaml(path)["a"] is not None
    path.write_text(_nested(MAX_YAML_DEPTH + 5))  # libyaml parses it (its own bound is 1000)
    with pytest.raises(ConfigError, match=f"^{path}: file is nested deeper than {MAX_YAML_DEPTH} levels$"):
        read_yaml(path)
    monkeypatch.delattr(yaml, "CSafeLoader", raising=False)  # PyYAML without libyaml: a recursive composer
    path.write_text(_nested(100_000))
    with pytest.raises(ConfigError, match=f"^{path}: terrain is nested deeper than {MAX_YAML_DEPTH} levels$"):
        read_yaml(path, what="terrain")


def test_yaml_too_large_is_refused_before_it_is_read(tmp_path, monkeypatch):
    import yaml

    path = tmp_path / "huge.yaml"
    with open(path, "wb") as f:  # 71 MB (sparse): an invalid YAML took 245 s, parsed twice
        f.truncate(71_000_000)
    monkeypatch.setattr(yaml, "load", _not_reached)
    with pytest.raises(ConfigError, match=rf"^{path}: suite file is 71,000,000 bytes; configuration files are limited"):
        read_yaml(path, what="suite file")
    assert MAX_YAML_BYTES < 71_000_000


def test_invalid_yaml_is_parsed_once_and_its_line_quoted(tmp_path, monkeypatch):
    import yaml

    path = tmp_path / "bad.yaml"
    path.write_text("format: 1\nseeds: [1, 2\nname: x\n")
    monkeypatch.setattr(yaml, "safe_load", _not_reached)  # no second, pure-Python parse for the message
    with pytest.raises(ConfigError, match=rf"^{path}: not valid YAML: .*\(line 3, column 5: 'name: x'\)$"):
        read_yaml(path)


# -- configuration that cannot run: refused before any run, exit 2 ------------------------------------


def test_demo_climb_beyond_the_shipped_ladder_is_refused_before_any_run(capsys, tmp_path, no_work):
    out = tmp_path / "demo"
    rc, err = _run(capsys, "demo", "--climb", "7", "--out", str(out), "--no-video")
    assert rc == 2 and err.count("\n") == 1, err
    assert err.startswith("natmo: error: climb 7: ladder seed 3: this goal cannot be reached") and (
        "the feet are to end on 'rung 6'" in err and "nothing graspable reaches 0.6 m above it" in err
    ), err
    assert not out.exists()

    from natmo.bench.demo import run_demo

    with pytest.raises(ConfigError, match="the feet are to end on 'rung 7'"):
        run_demo(out=out, climb=8, video=False)
    assert not out.exists()


def test_demo_climb_within_the_planners_bound_passes_the_check(tmp_path):
    from natmo.bench.demo import demo_tasks
    from natmo.bench.runner import check_runnable

    budgets = dict(seed=3, samplers=("primitive",), time_limit=1.0, total_time=1.0, max_samples=1)
    check_runnable(demo_tasks(**budgets, climb=6, out=tmp_path, library="", video=False), where="climb 6")
    with pytest.raises(ConfigError, match="^climb 7: ladder seed 3: .*nothing graspable reaches 0.6 m above"):
        check_runnable(demo_tasks(**budgets, climb=7, out=tmp_path, library="", video=False), where="climb 7")


def test_suite_whose_ladder_cannot_be_climbed_is_refused_before_any_run(capsys, tmp_path, no_work):
    from natmo.world.terrain import builtin_terrain

    text = builtin_terrain("ladder").read_text()
    assert "climb_rungs: 4 " in text
    (tmp_path / "ladder7.yaml").write_text(text.replace("climb_rungs: 4 ", "climb_rungs: 7 "))
    suite = tmp_path / "s7.yaml"
    suite.write_text("format: 1\nterrain: ladder7.yaml\nseeds: 1\nsamplers: [primitive]\nmax_samples: 100\n")
    out = tmp_path / "res"
    rc, err = _run(capsys, "bench", str(suite), "--out", str(out))
    assert rc == 2 and err.count("\n") == 1, err
    assert f"natmo: error: {suite}: s7 seed 0: this goal cannot be reached" in err, err
    assert "the feet are to end on 'rung 6'" in err and "nothing graspable reaches" in err, err
    assert not out.exists()


def test_demo_help_states_the_shipped_ladders_rungs(capsys):
    from natmo.world.terrain import builtin_terrain

    rungs = read_yaml(builtin_terrain("ladder"))["ladder"]["rungs"]
    with pytest.raises(SystemExit):
        main(["demo", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert f"rungs to climb on the shipped {rungs}-rung ladder" in text, text


# -- types at the env edges ---------------------------------------------------------------------------


def test_ladder_reach_refuses_a_list_of_strings_with_a_typed_error():
    import gymnasium

    import natmo.rl  # noqa: F401  (registers natmo/LadderReach-v0)

    env = gymnasium.make("natmo/LadderReach-v0")
    try:
        env.reset(seed=0)
        with pytest.raises(ConfigurationError, match=r"^action: not a numeric array"):
            env.step(["a"] * env.action_space.shape[0])
        with pytest.raises(ConfigurationError, match=r"^action: non-finite entries at indices \[8\]"):
            env.step(np.r_[np.zeros(8), np.nan])
    finally:
        env.close()
    with pytest.raises(ConfigError, match=r"^hand must be one of \['left_hand', 'right_hand'\], got \['a'\]"):
        gymnasium.make("natmo/LadderReach-v0", hand=["a"])


def test_rung_climb_refuses_a_plan_that_is_no_plan():
    import gymnasium

    import natmo.rl  # noqa: F401  (registers natmo/RungClimbRSI-v0)

    with pytest.raises(ConfigError, match=r"^plan: expected a Plan or a plan file path, got int 42$"):
        gymnasium.make("natmo/RungClimbRSI-v0", plan=42)


# -- one atomic writer, the user's normal permissions -------------------------------------------------


def test_atomic_write_commits_with_the_umask_or_leaves_nothing(tmp_path, umask_002):
    with AtomicWrite(tmp_path / "a.bin") as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".bin"  # writers choose their format by it
        tmp.write_bytes(b"x")
    with pytest.raises(KeyboardInterrupt), AtomicWrite(tmp_path / "b.bin") as tmp:
        tmp.write_bytes(b"half")
        raise KeyboardInterrupt
    atomic_write_bytes(tmp_path / "c" / "c.json", b"{}")
    assert _modes(tmp_path) == {"a.bin": umask_002, "c/c.json": umask_002}


def test_bench_writes_every_file_with_the_umask(tmp_path, umask_002):
    suite = tmp_path / "one.yaml"
    suite.write_text(
        "format: 1\nterrain: flat\nseeds: 1\nfamily:\n  distance: [0.3, 0.3]\nsamplers: [interpolated]\n"
        "time_limit: 600.0\ntotal_time: 3000.0\nmax_samples: 1500\nvalidate: false\n"
    )
    out = tmp_path / "res"
    assert main(["bench", str(suite), "--out", str(out)]) == 0
    modes = _modes(out)
    assert {"results.csv", "summary.md", "ompl.db", "planning.png", "motion.png"} <= set(modes), modes
    assert any(k.startswith("plans/") for k in modes) and any(k.startswith("logs/") for k in modes), modes
    assert set(modes.values()) == {umask_002}, modes


@pytest.mark.skipif(not HAVE_SB3, reason="stable-baselines3 not installed (pip install torch==2.13.0 natmo[rl])")
def test_rl_train_writes_model_zip_with_the_umask(capsys, tmp_path, umask_002):
    out = tmp_path / "rl"
    hp = '{"n_steps": 64, "batch_size": 32, "n_epochs": 1}'
    argv = ["rl", "train", "--env", "natmo/LadderReach-v0", "--steps", "64", "--eval-freq", "64"]
    argv += ["--eval-episodes", "1", "--checkpoint-freq", "64", "--hyperparameters", hp, "--out", str(out)]
    assert main([*argv, "--no-progress"]) == 0, capsys.readouterr().err
    modes = _modes(out)
    assert modes["model.zip"] == umask_002, modes  # was 0o600: stable-baselines3 saved to a mkstemp file
    assert set(modes.values()) == {umask_002}, modes
    assert not [p for p in out.rglob(".*")]  # no temporary file left


def test_validation_video_follows_the_umask(robot, flat, tmp_path, umask_002):
    from natmo.envs import plans
    from natmo.envs.render import rendering_available
    from natmo.envs.validation import validate

    ok, why = rendering_available()
    if not ok:
        pytest.skip(f"no OpenGL backend: {why}")
    plan = plans.stand_plan(robot, flat, duration=0.2)
    rep = validate(plan, robot=robot, video=tmp_path / "v.mp4", width=64, height=48, settle=0.0, print_report=False)
    assert rep.video is not None and _modes(tmp_path) == {"v.mp4": umask_002}  # was a hard-coded 0o644
