"""The result-row columns shared by the planner benchmark and the RL baseline.

A result row (one run of one method on one problem) is a dict with at least the keys of
:data:`RESULT_COLUMNS`; :func:`result_row` builds one and checks it. The measures in those columns
(joint travel, the torque integral, |L|...) are defined once, on timed motions, in
:mod:`natmo.world.measures` (it needs the robot: layer 2); this module has no robotics.
"""

from __future__ import annotations

from typing import Any

from natmo.errors import ConfigError

__all__ = ["RESULT_COLUMNS", "result_row"]

#: Columns of a result row, in table order. ``method``: e.g. ``"prior"``, ``"uniform"``, ``"rl-ppo"``;
#: ``success``: bool for one run, a rate in [0, 1] for an aggregate; ``time_s``: time to solution
#: [s] (RL: training wall time); ``samples``: samples drawn (RL: training environment steps);
#: ``joint_travel_*`` [rad], ``torque_integral`` (trapezoid ∫ tau^T tau dt) [N^2 m^2 s],
#: ``ang_mom_peak``/``ang_mom_mean`` (|L_G|) [kg m^2/s]: the measures of :mod:`natmo.world.measures`
#: (an RL row's are those of its executed rollout); ``budget``: the budget the run had, as text
#: (e.g. ``"ppo 100000 steps, 410 s"``).
RESULT_COLUMNS: tuple[str, ...] = (
    "method",
    "success",
    "time_s",
    "samples",
    "joint_travel_arms",
    "joint_travel_legs",
    "joint_travel_torso",
    "torque_integral",
    "ang_mom_peak",
    "ang_mom_mean",
    "budget",
)


def result_row(*, method: str, success: Any, time_s: float, samples: Any, budget: str, **metrics: Any) -> dict:
    """A result row with every :data:`RESULT_COLUMNS` key first (metrics not given are NaN), extras after.

    Raises:
        ConfigError: ``method`` empty or not a string.
    """
    if not isinstance(method, str) or not method:
        raise ConfigError(f"result row: method must be a non-empty string, got {method!r}")
    row: dict[str, Any] = {"method": method, "success": success, "time_s": time_s, "samples": samples}
    for key in RESULT_COLUMNS[4:-1]:
        row[key] = metrics.pop(key, float("nan"))
    row["budget"] = budget
    row.update(metrics)
    return row
