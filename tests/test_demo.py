"""``natmo demo`` runs through the bench runner: its tasks, rows and report (kept short: tiny budgets)."""

from __future__ import annotations

import json

import pytest

from natmo.bench.demo import demo_tasks, run_demo
from natmo.bench.runner import COLUMNS


def _tasks(tmp_path, **changes):
    args = dict(
        seed=3,
        samplers=("primitive", "uniform"),
        climb=2,
        time_limit=30.0,
        total_time=200.0,
        max_samples=3000,
        out=tmp_path,
        library=tmp_path / "lib",
        video=True,
    )
    return demo_tasks(**(args | changes))


def test_demo_tasks_are_the_runners_ladder_and_flat_runs(tmp_path):
    from natmo.io import read_yaml
    from natmo.planner import load_terrain
    from natmo.world.terrain import builtin_terrain

    tasks = _tasks(tmp_path, climb=3)
    assert [(t.suite, t.sampler, t.name) for t in tasks] == [
        ("ladder", "primitive", "ladder_primitive"),
        ("ladder", "uniform", "ladder_uniform"),
        ("flat", "primitive", "flat_primitive"),
        ("flat", "uniform", "flat_uniform"),
    ]
    for t in tasks:
        assert (t.seed, t.time_limit, t.total_time, t.max_samples) == (3, 30.0, 200.0, 3000)
        assert t.validate and t.video and not t.step_log
        assert t.out == str(tmp_path) and t.library == str(tmp_path / "lib")
    # the demo's terrains: the shipped ladder climbing `climb` rungs, its rungs drawn from the seed; the flat course
    cfg = read_yaml(builtin_terrain("ladder"), what="terrain config file")
    cfg["goal"]["climb_rungs"] = 3
    ladder = load_terrain(tasks[0].terrain, seed=3)
    assert ladder.climb_rungs == 3 and ladder.to_dict() == load_terrain(cfg, seed=3).to_dict()
    assert load_terrain(tasks[2].terrain, seed=3).to_dict() == load_terrain("flat", seed=3).to_dict()
    assert [t.name for t in _tasks(tmp_path, samplers=("fixed",))] == ["ladder_fixed", "flat_fixed"]


def test_demo_report_of_failed_runs(tmp_path, capsys):
    out = run_demo(out=tmp_path / "demo", samplers=("uniform",), max_samples=1, climb=1, video=False, total_time=3000.0)
    console = capsys.readouterr().out
    assert "ladder / uniform: plan FAILED (InfeasibleError" in console and "flat / uniform: plan FAILED" in console
    doc = json.loads((out / "summary.json").read_text())
    assert doc["format"] == "natmo-demo" and doc["seed"] == 3
    assert [(r["suite"], r["sampler"], r["success"]) for r in doc["runs"]] == [
        ("ladder", "uniform", False),
        ("flat", "uniform", False),
    ]
    assert all(set(r) == set(COLUMNS) for r in doc["runs"])  # the runner's row schema
    summary = (out / "summary.md").read_text()
    assert "| ladder | uniform | False |" in summary and "| flat | uniform | False |" in summary
    assert "- **ladder / uniform**: planning failed: InfeasibleError" in summary
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "summary.md"]  # no plan, no plot, no logs


@pytest.mark.parametrize("changes", [{"samplers": ()}, {"video": "yes"}])
def test_demo_refuses_bad_arguments(tmp_path, changes):
    from natmo.errors import ConfigError

    with pytest.raises(ConfigError, match=f"^{next(iter(changes))}: "):
        run_demo(out=tmp_path / "demo", **changes)
    assert not (tmp_path / "demo").exists()
