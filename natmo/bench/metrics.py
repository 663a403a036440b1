"""The measures of a planned motion, as a benchmark row's columns.

The measures themselves are :mod:`natmo.world.measures`' (one definition for planned, executed and
RL motions): here they are named as columns -- ``<measure>`` for the Plan as planned,
``<measure>_executed`` for its MuJoCo execution (:func:`natmo.envs.validate`'s report) -- and
the planner's own ``nominal_distance`` statistic is added.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from natmo.world.measures import MEASURES, executed, path_derivatives, plan_measures

if TYPE_CHECKING:
    from natmo.robot import Robot
    from natmo.world.plan import Plan

__all__ = ["MOTION_METRICS", "EXECUTED_METRICS", "path_derivatives", "plan_metrics", "executed_metrics"]

#: Planned figures a benchmark row may carry (suites may select among them): the measures, the
#: planner's ``nominal_distance``, the Plan's duration [s] and, on a ladder, its rungs per minute.
MOTION_METRICS = MEASURES + ("nominal_distance", "duration_s", "rungs_per_minute")
#: The executed value of each measure and the executed rungs per minute (NaN for a run that is not validated).
EXECUTED_METRICS = tuple(executed(m) for m in MEASURES) + ("rungs_per_minute_executed",)


def plan_metrics(plan: Plan, robot: Robot, *, solver: str = "daqp") -> dict[str, float]:
    """The Plan's measures as planned (:func:`natmo.world.measures.plan_measures`) and ``nominal_distance``.

    ``nominal_distance`` is the mean, over the steps that report it, of the planner's
    ``nominal_distance`` statistic (RMS joint-space distance of the path from the adapted
    nominal path); NaN when no step reports it.
    """
    nominal = [float(s.stats.nominal_distance) for s in plan.steps if np.isfinite(s.stats.nominal_distance)]
    return {
        **plan_measures(plan, robot, solver=solver),
        "nominal_distance": float(np.mean(nominal)) if nominal else float("nan"),
    }


def executed_metrics(measures: dict[str, float]) -> dict[str, float]:
    """A validation report's measures (:attr:`natmo.envs.validation.ValidationReport.measures`) as
    ``<measure>_executed`` columns."""
    return {executed(m): float(measures.get(m, float("nan"))) for m in MEASURES}  # rungs: the runner's
