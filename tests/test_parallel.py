"""natmo.parallel.run_tasks: the same results inline, on local processes and on Ray; failures recorded; bad input."""

from __future__ import annotations

import importlib.util
import os
import socket
import sys
import time
from dataclasses import dataclass

import numpy as np
import pytest

from natmo.errors import ConfigError
from natmo.parallel import TaskResult, run_tasks

HAVE_RAY = importlib.util.find_spec("ray") is not None


def seeded_task(task: dict) -> dict:
    """A tiny seeded computation (its value depends on the task's seed only)."""
    rng = np.random.default_rng(task["seed"])
    x = rng.normal(size=int(task.get("n", 8)))
    if task.get("crash"):
        raise RuntimeError(f"boom in task seed {task['seed']}")
    if task.get("die"):
        os._exit(3)  # the worker process dies (as after a segfault in a native library)
    return {"seed": task["seed"], "sum": float(x.sum()), "max": float(x.max())}


def _values(results: list[TaskResult]) -> list:
    return [(r.index, r.ok, r.value) for r in results]


TASKS = [{"seed": s, "n": 5 + s} for s in range(6)]


def test_inline_and_processes_give_the_same_results():
    inline = run_tasks(seeded_task, TASKS, workers=1, progress=False)
    procs = run_tasks(seeded_task, TASKS, workers=2, progress=False)
    assert [r.index for r in inline] == list(range(len(TASKS)))
    assert all(r.ok for r in inline)
    assert _values(inline) == _values(procs)
    assert all(r.seconds >= 0 for r in procs)


@dataclass(frozen=True)
class SeededTask:
    seed: int
    n: int = 8


def typed_task(task: SeededTask) -> dict:
    """seeded_task on a typed task."""
    return seeded_task({"seed": task.seed, "n": task.n})


def test_typed_tasks_run_alike_inline_and_on_processes():
    typed = [SeededTask(t["seed"], t["n"]) for t in TASKS]
    inline = run_tasks(typed_task, typed, workers=1, progress=False)
    procs = run_tasks(typed_task, typed, workers=2, progress=False)
    assert _values(inline) == _values(procs) == _values(run_tasks(seeded_task, TASKS, progress=False))
    with pytest.raises(ConfigError, match=r"tasks\[0\] must be a dict or a dataclass"):
        run_tasks(typed_task, [SeededTask], progress=False)  # the class, not an instance


def test_a_crashing_task_is_recorded_and_the_others_complete():
    tasks = TASKS[:3] + [{"seed": 99, "crash": True}] + TASKS[3:]
    for workers in (1, 2):
        res = run_tasks(seeded_task, tasks, workers=workers, progress=False)
        assert [r.ok for r in res] == [True, True, True, False, True, True, True]
        assert res[3].value is None and "RuntimeError: boom in task seed 99" in res[3].error
        assert "seeded_task" in res[3].error  # the traceback summary names the frame
        assert [r.value for r in res if r.ok] == [seeded_task(t) for t in TASKS]


def test_a_dying_worker_process_is_pinned_on_its_task():
    tasks = TASKS[:4] + [{"seed": 7, "die": True}] + TASKS[4:]
    res = run_tasks(seeded_task, tasks, workers=2, progress=False)
    assert [r.ok for r in res] == [True, True, True, True, False, True, True]
    assert "worker process died" in res[4].error
    assert [r.value for r in res if r.ok] == [seeded_task(t) for t in TASKS]


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"backend": "dask"}, "unknown backend 'dask'"),
        ({"workers": 0}, "workers must be an integer >= 1, got 0"),
        ({"workers": -2}, "got -2"),
        ({"workers": 1.5}, "got 1.5"),
        ({"address": "ray://h:10001"}, "only used by the ray backend"),
    ],
)
def test_bad_arguments_are_refused_at_once(kwargs, needle):
    with pytest.raises(ConfigError, match=needle.replace("(", r"\(").replace(")", r"\)")):
        run_tasks(seeded_task, TASKS, progress=False, **kwargs)


def test_an_empty_task_list_gives_no_results():
    assert run_tasks(seeded_task, [], workers=2, progress=False) == []
    if HAVE_RAY:
        assert run_tasks(seeded_task, [], backend="ray", progress=False) == []  # starts nothing


def test_bad_tasks_and_functions_are_refused():
    with pytest.raises(ConfigError, match=r"tasks\[1\] must be a dict"):
        run_tasks(seeded_task, [{"seed": 0}, 3], progress=False)
    with pytest.raises(ConfigError, match="tasks must be a list"):
        run_tasks(seeded_task, {"seed": 0}, progress=False)
    with pytest.raises(ConfigError, match="cannot be sent to worker processes"):
        run_tasks(lambda t: t, TASKS, workers=2, progress=False)


def test_ray_missing_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # as if Ray were not installed
    with pytest.raises(ConfigError, match=r"pip install natmo\[ray\]"):
        run_tasks(seeded_task, TASKS, backend="ray", progress=False)


def _closed_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


@pytest.mark.skipif(not HAVE_RAY, reason="ray not installed (pip install natmo[ray])")
def test_unreachable_ray_address_fails_fast_naming_it():
    address = f"ray://127.0.0.1:{_closed_port()}"
    t0 = time.monotonic()
    with pytest.raises(ConfigError, match=f"Ray address '{address}' unreachable"):
        run_tasks(seeded_task, TASKS, backend="ray", address=address, progress=False)
    assert time.monotonic() - t0 < 30
    with pytest.raises(ConfigError, match="Ray address 'nohostport'"):
        run_tasks(seeded_task, TASKS, backend="ray", address="nohostport", progress=False)


@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray", reason="ray not installed (pip install natmo[ray])")
    ray.init(num_cpus=2, include_dashboard=False, configure_logging=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def test_ray_backend_gives_the_local_results_and_records_failures(local_ray):
    local = run_tasks(seeded_task, TASKS, workers=1, progress=False)
    on_ray = run_tasks(seeded_task, TASKS, workers=2, backend="ray", progress=False)
    assert _values(on_ray) == _values(local)
    tasks = TASKS[:2] + [{"seed": 5, "crash": True}, {"seed": 6, "die": True}] + TASKS[2:]
    res = run_tasks(seeded_task, tasks, backend="ray", progress=False)
    assert [r.ok for r in res] == [True, True, False, False, True, True, True, True]
    assert "boom in task seed 5" in res[2].error
    assert res[3].error.startswith("Ray task failed")
    assert [r.value for r in res if r.ok] == [r.value for r in local]
    assert local_ray.is_initialized()  # run_tasks leaves a Ray it did not start running
