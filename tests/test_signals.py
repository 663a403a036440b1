"""SIGTERM (issue 34): what a job scheduler or ``timeout`` sends is handled as Ctrl-C is.

``natmo bench --workers 2`` is started on a suite whose first run plans in seconds while the
second does not end by itself; once the first run's Plan is written, SIGTERM goes to the parent
alone (``kill PID``, ``timeout``) or to its process group (``kill -TERM -PGID``, a scheduler).
Every process of the session (the parent, the fork server, the resource tracker, the workers) is
found by its session id in ``/proc`` and must be gone afterwards; nothing depends on timing (the
waits are for processes to start or end, with generous bounds).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")

_SUITE = (
    "format: 1\nterrain: flat\nseeds: 1\nfamily:\n  distance: [3.0, 3.5]\nsamplers: [interpolated, uniform]\n"
    "time_limit: 1.0e+6\ntotal_time: 1.0e+7\nmax_samples: 100000000\nvalidate: false\n"
)


def _session(sid: int) -> dict[int, tuple[str, str]]:
    """The live processes of session ``sid``: pid -> (state, command line); zombies (ended, not yet
    reaped by whoever adopted them) are left out."""
    found = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
            cmdline = Path(f"/proc/{entry}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:  # ended meanwhile
            continue
        state, _ppid, _pgrp, session = stat[stat.rindex(")") + 2 :].split()[:4]
        if int(session) == sid and state not in "ZX":
            found[int(entry)] = (state, cmdline)
    return found


def _wait(condition, *, bound_s: float, poll_s: float = 0.05) -> None:
    """Poll ``condition`` until it holds or ``bound_s`` (generous: a bound, never the measured
    quantity) has passed."""
    end = time.monotonic() + bound_s
    while not condition() and time.monotonic() < end:
        time.sleep(poll_s)


@pytest.mark.parametrize("target", ["parent", "group"])
def test_sigterm_in_bench_stops_every_process_and_leaves_nothing(tmp_path, target):
    suite = tmp_path / "halfway.yaml"
    suite.write_text(_SUITE)
    out, err_file = tmp_path / "results", tmp_path / "stderr.txt"
    argv = [sys.executable, "-m", "natmo.cli", "bench", str(suite), "--workers", "2", "--out", str(out)]
    with open(err_file, "w") as err:
        proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=err, cwd=tmp_path, start_new_session=True)
    try:
        _wait(lambda: list(out.glob("plans/*.json")) or proc.poll() is not None, bound_s=600)
        assert proc.poll() is None, err_file.read_text()  # one run written, the other still planning
        before = _session(proc.pid)
        commands = " ".join(cmd for _, cmd in before.values())
        # the parent, the resource tracker, the fork server and its two workers
        assert len(before) >= 5 and "resource_tracker" in commands and "forkserver" in commands, before
        if target == "group":
            os.killpg(proc.pid, signal.SIGTERM)
        else:
            os.kill(proc.pid, signal.SIGTERM)
        rc = proc.wait(timeout=120)
        # the fork server and the resource tracker end when the parent's pipes close, just after it
        _wait(lambda: not _session(proc.pid), bound_s=60)
        left = _session(proc.pid)
    finally:
        for pid in _session(proc.pid):  # never leave a process of the test behind
            os.kill(pid, signal.SIGKILL)
    text = err_file.read_text()
    assert rc == 143, text
    assert not left, f"still running after SIGTERM: {left}"
    for pid in before:  # each process seen before the signal is gone (not merely out of the session)
        if pid != proc.pid:
            stat = Path(f"/proc/{pid}/stat")
            assert not stat.exists() or stat.read_text().split(")")[-1].split()[0] in "ZX", pid
    assert text.rstrip("\n").splitlines()[-1] == "natmo: terminated", text
    assert "Traceback" not in text and "leaked" not in text, text  # no leaked semaphores either
    assert not out.exists()  # the new results folder is removed with what the run wrote: no half of it
    assert sorted(p.name for p in tmp_path.iterdir()) == ["halfway.yaml", "stderr.txt"]


def test_sigterm_handler_is_restored_and_raises_terminated():
    from natmo.parallel import Terminated, sigterm_as_interrupt

    previous = signal.getsignal(signal.SIGTERM)
    with pytest.raises(Terminated), sigterm_as_interrupt():
        signal.raise_signal(signal.SIGTERM)  # its Python handler runs before raise_signal returns
    assert signal.getsignal(signal.SIGTERM) == previous
    assert issubclass(Terminated, KeyboardInterrupt)  # every interrupt handler (folders, pools) applies
