"""Typed result rows (natmo.metrics.ResultRow): the columns, exact round trips through CSV and JSON,
and files with a missing, unknown or unreadable column refused naming the file, row and column."""

from __future__ import annotations

import csv
import json
import math
from dataclasses import fields, replace

import numpy as np
import pytest

from natmo.bench.metrics import EXECUTED_METRICS, MOTION_METRICS
from natmo.bench.runner import COLUMNS, VALIDATION_FIGURES
from natmo.bench.suite import RUN_METRICS
from natmo.errors import ConfigError, LibraryError
from natmo.io import json_bytes, write_versioned_json
from natmo.metrics import (
    BENCH_COLUMNS,
    MEASURES,
    RESULT_COLUMNS,
    RL_EPISODE_COLUMNS,
    ResultRow,
    executed,
    read_csv,
    write_csv,
)
from natmo.world import measures

NAN = math.nan


def _rows() -> list[ResultRow]:
    """Rows with every kind of value: NaN and None, True/False/None, texts with commas, quotes and newlines."""
    planned = ResultRow(
        suite="tiny",
        seed=0,
        sampler="primitive",
        success=True,
        time_s=0.1 + 0.2,
        samples=0,
        validity_checks=163,
        nodes=114,
        steps=4,
        steps_without_primitive=0,
        torque_integral=23674.07360711096,
        grasp_load_peak=0.0,
        nominal_distance=1e-300,
        base_tilt_max=-0.0,
        plan="plans/tiny_primitive_000.plan.json",
    )
    executed_run = replace(
        planned, seed=1, validated=False, torque_integral_executed=math.inf, video_message="no GL: 'egl', \"osmesa\""
    )
    failed = ResultRow(suite="tiny", seed=2, sampler="uniform", error="InfeasibleError: a, b\nand a second line")
    validated = replace(planned, seed=3, validated=True, video="videos/x.mp4", foot_slip=0.25, error="log: disk full")
    return [planned, executed_run, failed, validated]


def test_the_row_has_the_benchmark_columns_in_file_order():
    names = [f.name for f in fields(ResultRow)]
    assert BENCH_COLUMNS == tuple(names[: len(BENCH_COLUMNS)])
    assert (
        COLUMNS
        == BENCH_COLUMNS
        == (
            ("suite", "seed", "sampler")
            + RUN_METRICS
            + ("steps_without_primitive",)
            + MOTION_METRICS
            + EXECUTED_METRICS
            + VALIDATION_FIGURES
            + ("error", "plan", "video", "video_message")
        )
    )
    assert len(BENCH_COLUMNS) == 47
    assert measures.MEASURES is MEASURES and measures.executed is executed
    assert set(RESULT_COLUMNS) <= set(RL_EPISODE_COLUMNS)
    assert [ResultRow(seed=0).value(c) for c in RL_EPISODE_COLUMNS]  # every column has a field
    kinds = {f.name: f.type for f in fields(ResultRow)}
    assert kinds["success"] == "bool" and kinds["seed"] == "int" and kinds["samples"] == "int | None"
    assert kinds["validated"] == "bool | None" and kinds["error"] == "str | None"
    assert all(kinds[m] == "float" and kinds[executed(m)] == "float" for m in MEASURES)


def test_rows_round_trip_exactly_through_csv_and_json(tmp_path):
    rows = _rows()
    path = write_csv(tmp_path / "results.csv", rows)
    back = read_csv(path)
    assert back == rows  # NaN, None, -0.0, inf, texts with commas, quotes and newlines
    assert back[2].samples is None and back[2].validated is None and back[2].plan is None and back[2].error
    assert back[1].validated is False and back[3].validated is True and math.isnan(back[0].ang_mom_peak)
    assert path.read_bytes() == write_csv(tmp_path / "again.csv", back).read_bytes()  # the same text again
    for r in rows:
        assert ResultRow.from_csv_dict(r.to_csv_dict()) == r
        from_json = ResultRow.from_dict(json.loads(json_bytes(r.to_dict())))  # strict JSON: NaN written as null
        assert from_json == (replace(r, torque_integral_executed=NAN) if r.seed == 1 else r)  # ... and inf alike


def test_the_csv_text_is_what_natmo_bench_has_always_written(tmp_path):
    """Values as Python's ``csv`` writes them: repr of floats, ``nan``, ``True``, an empty cell for no
    text and for ``validated`` unknown, a count that is not known as ``nan``."""
    row = ResultRow(suite="tiny", seed=1, sampler="uniform", success=True, time_s=2.5, samples=1677, steps=6)
    row = replace(row, joint_travel_arms=16.494185601278737, plan="plans/p.json")
    lines = write_csv(tmp_path / "r.csv", [row, ResultRow(seed=0, error="crash: x")]).read_text().splitlines()
    assert lines[0] == ",".join(BENCH_COLUMNS)
    cells = dict(zip(BENCH_COLUMNS, lines[1].split(","), strict=True))
    assert cells["seed"] == "1" and cells["success"] == "True" and cells["time_s"] == "2.5"
    assert cells["samples"] == "1677" and cells["nodes"] == "nan" and cells["validated"] == ""
    assert cells["joint_travel_arms"] == "16.494185601278737" and cells["torque_integral"] == "nan"
    assert cells["error"] == "" and cells["plan"] == "plans/p.json" and cells["video"] == ""
    failed = dict(zip(BENCH_COLUMNS, lines[2].split(","), strict=True))
    assert failed["success"] == "False" and failed["samples"] == "nan" and failed["error"] == "crash: x"


def _write(path, header, *lines):
    """A CSV file of a header and lines of cells."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        for line in ([header] if header else []) + list(lines):
            writer.writerow(line)
    return path


def test_a_csv_with_a_missing_or_unknown_column_is_refused_naming_it(tmp_path):
    good = list(ResultRow(seed=0).to_csv_dict().values())
    missing = _write(tmp_path / "missing.csv", [c for c in BENCH_COLUMNS if c != "nodes"], good)
    with pytest.raises(LibraryError, match=r"missing\.csv: missing column\(s\) \['nodes'\]$"):
        read_csv(missing)
    unknown = _write(tmp_path / "unknown.csv", [*BENCH_COLUMNS, "beauty"], good + ["1"])
    with pytest.raises(LibraryError, match=r"unknown\.csv: unknown column\(s\) \['beauty'\]$"):
        read_csv(unknown)
    with pytest.raises(LibraryError, match=r"empty; no header"):
        read_csv(_write(tmp_path / "empty.csv", []))
    with pytest.raises(LibraryError, match=r"long\.csv: row 1: more cells than the header"):
        read_csv(_write(tmp_path / "long.csv", BENCH_COLUMNS, good + ["extra"]))
    with pytest.raises(LibraryError, match=r"not found"):
        read_csv(tmp_path / "nothing.csv")


def test_a_value_that_does_not_parse_is_refused_naming_row_and_column(tmp_path):
    rows = [r.to_csv_dict() for r in _rows()[:2]]
    for column, bad in (
        ("samples", "many"),
        ("samples", "4.0"),
        ("seed", "nan"),
        ("success", "yes"),
        ("validated", "1"),
        ("torque_integral", ""),
        ("time_s", "fast"),
    ):
        lines = [list(rows[0].values()), list((rows[1] | {column: bad}).values())]
        path = _write(tmp_path / "bad.csv", BENCH_COLUMNS, *lines)
        with pytest.raises(LibraryError, match=rf"bad\.csv: row 2: column '{column}': '{bad}' is not "):
            read_csv(path)
    short = _write(tmp_path / "short.csv", BENCH_COLUMNS, ["tiny", "0", "uniform"])
    with pytest.raises(LibraryError, match=r"short\.csv: row 1: column 'success': None is not bool"):
        read_csv(short)


def test_json_rows_are_checked_alike():
    d = ResultRow(seed=0).to_dict()
    with pytest.raises(LibraryError, match=r"runs\[3\]: missing column\(s\) \['plan'\]"):
        ResultRow.from_dict({k: v for k, v in d.items() if k != "plan"}, where="runs[3]")
    with pytest.raises(LibraryError, match=r"column 'samples': 'many' is not int \| None"):
        ResultRow.from_dict(d | {"samples": "many"})
    with pytest.raises(LibraryError, match=r"column 'success': 1 is not bool"):
        ResultRow.from_dict(d | {"success": 1})
    with pytest.raises(LibraryError, match="not a mapping"):
        ResultRow.from_dict([1, 2])


def test_a_row_is_built_of_values_of_its_kinds():
    r = ResultRow(seed=np.int64(3), samples=np.int64(7), time_s=np.float64(0.5), success=np.True_, steps=2)
    assert type(r.seed) is int and type(r.samples) is int and type(r.time_s) is float and r.success is True
    assert ResultRow(seed=0, time_s=2).time_s == 2.0 and type(ResultRow(seed=0, time_s=2).time_s) is float
    assert ResultRow(seed=0, error="").error is None  # no text is None
    assert ResultRow(seed=0, torque_integral=float("nan")) == ResultRow(seed=0)  # the same unknowns: equal rows
    for bad in ({"samples": 1.5}, {"success": "True"}, {"time_s": None}, {"seed": True}, {"error": 3}):
        with pytest.raises(ConfigError, match=f"result row: {next(iter(bad))} must be "):
            ResultRow(**({"seed": 0} | bad))


def test_rl_eval_episodes_are_result_rows_and_a_bad_one_is_refused(tmp_path):
    from natmo.rl.evaluation import EVAL_FORMAT, EVAL_VERSION, read_eval

    episode = ResultRow(
        method="rl-ppo",
        success=True,
        time_s=410.0,
        samples=100000,
        budget="ppo 100000 steps, 410 s",
        seed=11,
        env="natmo/LadderReach-v0",
        episode_return=12.5,
        episode_length=200,
        fall_reason="",
        rollout_s=1.5,
        torque_integral=2.0,
        torque_integral_executed=2.0,
    )
    written = episode.to_dict(RL_EPISODE_COLUMNS)
    assert list(written)[: len(RESULT_COLUMNS)] == list(RESULT_COLUMNS) and written["return"] == 12.5
    assert written["fall_reason"] == "" and math.isnan(written["ang_mom_peak"]) and "suite" not in written
    summary = dict.fromkeys(RESULT_COLUMNS, 1.0)

    def write(episodes):
        body = {"summary": summary, "episodes": episodes}
        return write_versioned_json(
            tmp_path / "eval.json", fmt=EVAL_FORMAT, version=EVAL_VERSION, robot_hash=None, body=body
        )

    assert read_eval(write([written])).episodes == [episode]
    with pytest.raises(LibraryError, match=r"eval\.json: episodes\[1\]: column 'return': 'high' is not float"):
        read_eval(write([written, written | {"return": "high"}]))
    with pytest.raises(LibraryError, match=r"episodes\[0\]: unknown column\(s\) \['colour'\]"):
        read_eval(write([written | {"colour": "red"}]))


def test_the_report_refuses_a_bench_folder_whose_rows_do_not_read(tmp_path):
    from natmo.bench.report import build_report

    rows = [r.to_csv_dict() for r in _rows()]
    _write(tmp_path / "bench" / "results.csv", BENCH_COLUMNS, *[list((r | {"steps": "four"}).values()) for r in rows])
    with pytest.raises(LibraryError, match=r"results\.csv: row 1: column 'steps': 'four' is not int \| None"):
        build_report(tmp_path / "report", bench=tmp_path / "bench", only=["planner"])
    assert not (tmp_path / "report").exists()  # refused before any section, nothing written


def test_an_rl_evaluation_gives_result_rows_that_its_file_holds_exactly(tmp_path):
    """``evaluate`` with a policy that holds still (no stable-baselines3 needed): typed episode rows."""
    import gymnasium

    import natmo.rl  # noqa: F401  (registers natmo/LadderReach-v0)
    from natmo.rl.envs import REACH_ENV_ID
    from natmo.rl.evaluation import LoadedModel, evaluate, read_eval, write_eval

    env = gymnasium.make(REACH_ENV_ID)
    shape = env.action_space.shape
    env.close()

    class Still:
        def set_random_seed(self, seed):
            pass

        def predict(self, obs, deterministic=True):
            return np.zeros(shape, np.float32), None

    side = {"algo": "ppo", "timesteps": 10, "wall_time_s": 1.0, "n_envs": 1, "seed": 0, "model_sha256": "x"}
    lm = LoadedModel(Still(), side, tmp_path / "model.zip", REACH_ENV_ID)
    res = evaluate(lm, episodes=2, seed=5)
    assert [r.seed for r in res.episodes] == [5, 6] and all(isinstance(r, ResultRow) for r in res.episodes)
    r = res.episodes[0]
    assert r.method == "rl-ppo" and r.env == REACH_ENV_ID and r.samples == 10 and type(r.episode_length) is int
    assert r.torque_integral == r.torque_integral_executed > 0 and r.suite == "" and r.validated is None
    assert res.summary["return"] == pytest.approx(np.mean([e.episode_return for e in res.episodes]))
    assert res.summary["episode_length"] == np.mean([e.episode_length for e in res.episodes])
    back = read_eval(write_eval(tmp_path / "eval.json", res, model=lm))
    assert back.episodes == res.episodes and back.summary["method"] == "rl-ppo"
