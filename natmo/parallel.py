"""Run many independent seeded tasks: inline, on local processes, or as Ray tasks on a cluster.

Benchmark suites and primitive-library builds are many independent runs. :func:`run_tasks` runs a
top-level function on each task (a dict or a dataclass such as :class:`natmo.bench.suite.BenchTask`,
carrying its own seed) and returns one :class:`TaskResult` per task, in task order. Because every
task is seeded by itself, the values do not depend on ``workers`` or on the backend.

Backends:

* ``"local"``, ``workers == 1``: inline, in this process.
* ``"local"``, ``workers > 1``: a :class:`concurrent.futures.ProcessPoolExecutor` with the
  ``forkserver`` start method (MuJoCo, Pinocchio and OMPL do not mix well with ``fork``; a fresh
  interpreter per worker costs its imports once, not per task). If a worker process dies (a
  segfault in a native library), the tasks it left unfinished are run again one at a time in fresh
  processes, so that the crash is recorded as the failure of the task that caused it and the
  others complete.
* ``"ray"``: each task is one Ray task (``num_cpus=1``, no retries); results stream back as they
  finish, with a progress bar. ``address=None`` starts a local Ray instance with ``workers`` CPUs
  (or uses the one this process already started); ``"auto"``, ``"HOST:6379"`` or
  ``"ray://HOST:10001"`` connect to a running cluster (natmo must be installed on its nodes).

A task that raises is recorded as that task's failure (``ok=False``, the exception and the last
frames of its traceback in ``error``); the other tasks go on. An interrupt (Ctrl-C) is not a task's
failure: local workers ignore SIGINT (a terminal sends it to the whole process group), the parent
stops them (SIGTERM, which unwinds a task as an exit so that its atomic writes remove their
temporary files; SIGKILL after a grace period) and only then lets the KeyboardInterrupt propagate.
SIGTERM to the parent (a job scheduler, ``timeout``, ``kill``) is handled the same way inside
:func:`sigterm_as_interrupt` (the ``natmo`` command runs every subcommand in it): it raises
:class:`Terminated`, a KeyboardInterrupt, so the same unwinding stops the workers and removes a
half-written results folder.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
import pickle
import signal
import socket
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any
from urllib.parse import urlparse

from natmo.errors import ConfigError

__all__ = ["TaskResult", "run_tasks", "BACKENDS", "Terminated", "sigterm_as_interrupt"]

BACKENDS = ("local", "ray")
_START_METHOD = "forkserver"
# Imported once by the fork server, so that each worker forks with them loaded. Measured on the
# 2-core machines, a pool of 2 running 4 tasks that each build FlatWalk-v0: spawn 4.2 s, forkserver
# 3.6 s; forkserver with this preload 2.95 s for the first pool (it starts the fork server) and
# 0.75 s for every later pool in the process.
_PRELOAD = ["natmo", "natmo.robot"]
_RAY_CONNECT_TIMEOUT_S = 5.0
_TRACEBACK_FRAMES = 4
# How long an interrupted pool's workers get to unwind (their atomic writes remove their temporary
# files) after SIGTERM, before they are killed.
_STOP_GRACE_S = 10.0


@dataclass(frozen=True)
class TaskResult:
    """The outcome of one task.

    Attributes:
        index: Position of the task in the list given to :func:`run_tasks`.
        ok: Whether the task returned (False: it raised, or its process died).
        value: What the task returned (None when ``ok`` is False).
        error: ``"ExceptionType: message"`` and a short traceback summary (None when ``ok``).
        seconds: Wall time of the task in its worker [s] (0 when its process died).
    """

    index: int
    ok: bool
    value: Any = None
    error: str | None = None
    seconds: float = 0.0


class Terminated(KeyboardInterrupt):
    """SIGTERM received inside :func:`sigterm_as_interrupt`: an interrupt from outside (a job
    scheduler, ``timeout``, ``kill``), unwound exactly as Ctrl-C (workers stopped, half-written
    results removed); the ``natmo`` command then exits with status 143 (128 + SIGTERM)."""


def _raise_terminated(signum, frame) -> None:
    # one stop: a second SIGTERM (a scheduler's reminder, the process group's copy) must not cut
    # the cleanup of the first short; SIGKILL still ends the process
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise Terminated(f"terminated by signal {signum}")


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Within the block, SIGTERM raises :class:`Terminated` in the main thread instead of ending the
    process at once (which would leave its worker processes running and its files half-written).
    The previous handler is restored on exit. Outside the main thread (where Python cannot set
    signal handlers) the block runs unchanged."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _error_text(exc: BaseException) -> str:
    tb = traceback.extract_tb(exc.__traceback__)[-_TRACEBACK_FRAMES:]
    frames = "; ".join(f"{f.filename.rsplit('/', 1)[-1]}:{f.lineno} in {f.name}" for f in tb)
    return f"{type(exc).__name__}: {exc}" + (f" [{frames}]" if frames else "")


def _call(fn: Callable[[dict], Any], index: int, task: dict) -> TaskResult:
    """Run one task, catching what it raises (top level: runs in worker processes and Ray tasks)."""
    t0 = time.perf_counter()
    try:
        value = fn(task)
    except Exception as exc:  # a task's failure is a result, not the end of the suite
        return TaskResult(index, False, None, _error_text(exc), time.perf_counter() - t0)
    return TaskResult(index, True, value, None, time.perf_counter() - t0)


def _progress_bar(total: int, *, enabled: bool, desc: str):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc or "tasks", disable=not enabled, file=sys.stderr, dynamic_ncols=True)


def _check(fn, tasks, workers, backend) -> list:
    if backend not in BACKENDS:
        raise ConfigError(f"backend: unknown backend {backend!r}; choose one of {list(BACKENDS)}")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"workers must be an integer >= 1, got {workers!r}")
    if not callable(fn):
        raise ConfigError(f"fn must be callable, got {type(fn).__name__}")
    if isinstance(tasks, dict | str | bytes) or not isinstance(tasks, Iterable):
        raise ConfigError(f"tasks must be a list of task dicts, got {type(tasks).__name__}")
    tasks = list(tasks)
    for i, t in enumerate(tasks):
        if not isinstance(t, dict) and not (dataclasses.is_dataclass(t) and not isinstance(t, type)):
            raise ConfigError(
                f"tasks[{i}] must be a dict or a dataclass (carrying its own seed), got {type(t).__name__}"
            )
    return tasks


def _check_picklable(fn, tasks: list) -> None:
    try:
        pickle.dumps(fn)
    except Exception as exc:
        name = getattr(fn, "__qualname__", repr(fn))
        raise ConfigError(
            f"fn {name!r} cannot be sent to worker processes ({exc}); pass a top-level function of an importable module"
        ) from None
    for i, t in enumerate(tasks):
        try:
            pickle.dumps(t)
        except Exception as exc:
            raise ConfigError(f"tasks[{i}] cannot be sent to worker processes ({exc})") from None


def run_tasks(
    fn: Callable[[Any], Any],
    tasks: Iterable[Any],
    *,
    workers: int = 1,
    backend: str = "local",
    address: str | None = None,
    progress: bool = True,
    desc: str = "",
) -> list[TaskResult]:
    """Run ``fn(task)`` for every task and return the results in task order.

    Args:
        fn: A top-level (picklable) function taking one task and returning a JSON-able value.
        tasks: Task dicts or dataclass instances; each carries everything its run needs, its seed included.
        workers: Parallel workers: local processes, or the CPUs of a local Ray instance (a Ray
            cluster given by ``address`` uses its own CPUs).
        backend: ``"local"`` or ``"ray"``.
        address: Ray only: ``None`` or ``"local"`` (start locally, or use the Ray this process
            already started), ``"auto"``, ``"HOST:PORT"`` or ``"ray://HOST:PORT"``.
        progress: Show a progress bar (on stderr).
        desc: Label of the progress bar.

    Returns:
        One :class:`TaskResult` per task, ``results[i].index == i``.

    Raises:
        ConfigError: An unknown backend, ``workers < 1``, tasks that are neither dicts nor dataclasses, a function or
            task that cannot be sent to another process, an ``address`` with the local backend,
            Ray not installed, or a Ray address that does not answer -- all before any task runs.
    """
    tasks = _check(fn, tasks, workers, backend)
    if backend == "ray" and address == "local":
        address = None
    if backend == "local":
        if address is not None:
            raise ConfigError(f"address {address!r} is only used by the ray backend (backend='local' given)")
        if workers == 1 or len(tasks) <= 1:
            return _run_inline(fn, tasks, progress=progress, desc=desc)
        _check_picklable(fn, tasks)
        return _run_processes(fn, tasks, workers=workers, progress=progress, desc=desc)
    return _run_ray(fn, tasks, workers=workers, address=address, progress=progress, desc=desc)


def _run_inline(fn, tasks: list, *, progress: bool, desc: str) -> list[TaskResult]:
    results = []
    with _progress_bar(len(tasks), enabled=progress, desc=desc) as bar:
        for i, task in enumerate(tasks):
            results.append(_call(fn, i, task))
            bar.update(1)
    return results


def _run_processes(fn, tasks: list, *, workers: int, progress: bool, desc: str) -> list[TaskResult]:
    ctx = multiprocessing.get_context(_START_METHOD)
    if _START_METHOD == "forkserver":
        ctx.set_forkserver_preload(_PRELOAD)  # no effect once the fork server runs
    results: dict[int, TaskResult] = {}
    with _progress_bar(len(tasks), enabled=progress, desc=desc) as bar:
        pending = list(range(len(tasks)))
        # First pass: all workers. After a worker dies, the unfinished tasks run one at a time in a
        # fresh single-process pool each time a crash happens, so a crash is pinned on its task.
        pool_size = min(workers, len(tasks))
        while pending:
            crashed = _pool_pass(fn, tasks, pending, results, ctx=ctx, size=pool_size, bar=bar)
            pending = [i for i in pending if i not in results]
            if crashed is not None:  # only known exactly when a single task was in flight
                results[crashed] = TaskResult(crashed, False, None, "worker process died (crashed or was killed)", 0.0)
                bar.update(1)
                pending.remove(crashed)
            pool_size = 1 if crashed is not None or pending else pool_size
    return [results[i] for i in range(len(tasks))]


_IN_TASK = False  # in a worker process: whether a task is running (see _exit_on_sigterm)


def _worker_init() -> None:
    """In each worker: Ctrl-C (SIGINT, sent by a terminal to the whole process group) is the parent's
    to handle, so a worker prints no traceback of its own; SIGTERM (the parent stopping the pool)
    unwinds a running task as an exit, so atomic writes remove their temporary files."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _exit_on_sigterm)


def _exit_on_sigterm(signum, frame) -> None:
    if _IN_TASK:  # unwind the task (its finally blocks run); _worker_call then ends the process
        raise SystemExit(128 + signum)
    os._exit(128 + signum)  # idle in the executor's queue: a SystemExit there can hang the pool's shutdown


def _worker_call(fn: Callable[[dict], Any], index: int, task: dict) -> TaskResult:
    """:func:`_call` in a worker process: a SIGTERM during the task unwinds it, then ends the process."""
    global _IN_TASK
    _IN_TASK = True
    try:
        return _call(fn, index, task)
    except SystemExit as stop:
        os._exit(stop.code if isinstance(stop.code, int) else 1)
    finally:
        _IN_TASK = False


class _RecordingContext:
    """A multiprocessing context that forwards to ``context`` and keeps every process it makes.

    Given to a :class:`ProcessPoolExecutor` as its ``mp_context``, :attr:`processes` lists the pool's
    workers (the executor has no public list of them), which :func:`_stop_pool` ends on an interrupt.
    """

    def __init__(self, context):
        self.context = context
        self.processes: list = []

    def __getattr__(self, name: str):
        if name == "context":  # not set yet (a copy being built): no recursion
            raise AttributeError(name)
        return getattr(self.context, name)

    def Process(self, *args, **kwargs):  # noqa: N802 (multiprocessing's name)
        process = self.context.Process(*args, **kwargs)
        self.processes.append(process)
        return process


def _stop_pool(pool: ProcessPoolExecutor, procs: list) -> None:
    """Stop a pool at once (an interrupt): cancel what has not started, end the running tasks (SIGTERM,
    then SIGKILL after a grace period) and wait for every worker (``procs``, the processes its
    context made), so nothing writes after we return."""
    procs = list(procs)
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        if p.is_alive():
            p.terminate()
    deadline = time.monotonic() + _STOP_GRACE_S
    for p in procs:
        p.join(max(0.0, deadline - time.monotonic()))
        if p.is_alive():
            p.kill()
            p.join()


def _pool_pass(fn, tasks, pending, results, *, ctx, size, bar) -> int | None:
    """Run ``pending`` on a pool of ``size``; return the crashed task when ``size == 1`` and one crashed.

    An interrupt (KeyboardInterrupt) stops the pool's workers quietly before it propagates."""
    recording = _RecordingContext(ctx)
    pool = ProcessPoolExecutor(max_workers=size, mp_context=recording, initializer=_worker_init)
    try:
        crashed = _pool_run(pool, fn, tasks, pending, results, size=size, bar=bar)
    except BaseException:
        _stop_pool(pool, recording.processes)
        raise
    pool.shutdown(wait=True)
    return crashed


def _pool_run(pool, fn, tasks, pending, results, *, size, bar) -> int | None:
    """The pass itself on an open pool (see :func:`_pool_pass`)."""
    if size == 1:  # one at a time: a broken pool names its task
        for i in pending:
            try:
                results[i] = pool.submit(_worker_call, fn, i, tasks[i]).result()
            except BrokenProcessPool:
                return i
            bar.update(1)
        return None
    futures = {pool.submit(_worker_call, fn, i, tasks[i]): i for i in pending}
    not_done = set(futures)
    while not_done:
        done, not_done = wait(not_done, return_when=FIRST_COMPLETED)
        for f in done:
            try:
                results[futures[f]] = f.result()
            except BrokenProcessPool:
                continue  # rerun later, one at a time
            bar.update(1)
    return None


def _ray_module():
    try:
        import ray
    except ImportError:
        raise ConfigError("backend 'ray' needs Ray, which is not installed: pip install natmo[ray]") from None
    return ray


def _probe(address: str) -> None:
    """Fail fast (a TCP connect with a short timeout) when a Ray address does not answer."""
    if address == "auto":
        return
    url = urlparse(address if "://" in address else f"tcp://{address}")
    if not url.hostname or url.port is None:
        raise ConfigError(f"Ray address {address!r}: expected 'auto', 'HOST:PORT' or 'ray://HOST:PORT'")
    try:
        with socket.create_connection((url.hostname, url.port), timeout=_RAY_CONNECT_TIMEOUT_S):
            pass
    except OSError as exc:
        raise ConfigError(
            f"Ray address {address!r} unreachable ({exc}); start a cluster with `ray start --head` "
            "and pass its address, or leave the address out to run Ray locally"
        ) from None


def _ray_init(ray, *, address: str | None, workers: int) -> bool:
    """Connect to or start Ray; return whether this call started it (and so must shut it down)."""
    if ray.is_initialized():
        return False
    kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": True, "configure_logging": False}
    if address is None:
        kwargs["num_cpus"] = workers
    else:
        _probe(address)
        kwargs["address"] = address
    try:
        ray.init(**kwargs)
    except (ConnectionError, RuntimeError, TimeoutError, ValueError) as exc:
        where = f"Ray address {address!r}" if address is not None else "a local Ray instance"
        raise ConfigError(f"could not connect to {where}: {exc}") from None
    return True


def _run_ray(fn, tasks: list, *, workers: int, address: str | None, progress: bool, desc: str) -> list[TaskResult]:
    ray = _ray_module()
    if address is not None and not isinstance(address, str):
        raise ConfigError(f"Ray address must be a string, got {type(address).__name__}")
    if not tasks:
        return []
    started = _ray_init(ray, address=address, workers=workers)
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(_call)
        fn_ref = ray.put(fn)
        refs = {remote.remote(fn_ref, i, task): i for i, task in enumerate(tasks)}
        results: dict[int, TaskResult] = {}
        todo = list(refs)
        with _progress_bar(len(tasks), enabled=progress, desc=desc) as bar:
            while todo:
                done, todo = ray.wait(todo, num_returns=1)
                for ref in done:
                    i = refs[ref]
                    try:
                        results[i] = ray.get(ref)
                    except Exception as exc:  # the task's worker died, was cancelled, or could not run it
                        results[i] = TaskResult(i, False, None, f"Ray task failed: {type(exc).__name__}: {exc}", 0.0)
                    bar.update(1)
        return [results[i] for i in range(len(tasks))]
    finally:
        if started:
            ray.shutdown()
