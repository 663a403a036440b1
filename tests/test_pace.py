"""Time-optimal parameterization (natmo.world.pace, natmo.world.pacing): known answers, what binds,
bad input, the hold, and a Plan timed anew."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from natmo.errors import ConfigError, InfeasibleError
from natmo.robot import Robot
from natmo.robot.contacts import Stance, make_contact
from natmo.world.pace import PaceLimits, check_comfort, time_optimal
from natmo.world.pacing import (
    DEFAULT_HOLD,
    QUASI_STATIC,
    PaceOptions,
    pace_options,
    pace_path,
    quasi_static_times,
    strip_hold,
    time_plan,
)


@pytest.fixture(scope="module")
def robot():
    return Robot.load("hrp2")


@pytest.fixture(scope="module")
def standing(robot):
    q = robot.posture("half_sitting")
    return q, Stance([make_contact(robot, n, q=q) for n in ("left_foot", "right_foot")])


def _head_turn(robot, q, length: float, n: int = 41) -> np.ndarray:
    """The head yawing by ``length`` [rad], everything else still."""
    j = robot.joint_index("HEAD_JOINT0")
    path = np.repeat(q[None], n, axis=0)
    path[:, 7 + j] = np.linspace(-length / 2, length / 2, n)
    return path


def test_a_one_joint_path_under_its_velocity_limit_lasts_its_length_over_the_limit(robot, standing):
    q, stance = standing
    v = robot.velocity_limit[robot.joint_index("HEAD_JOINT0")]  # 2 rad/s
    path = _head_turn(robot, q, 1.0)
    # no acceleration bound to speak of: the head's torque limit accelerates it within a few ms
    fast = time_optimal(robot, path, stance, limits=PaceLimits(accel_cap=1e4, grid_step=0.01))
    assert fast.duration == pytest.approx(1.0 / v, rel=0.025)
    assert fast.duration >= 1.0 / v  # never faster than the limit allows
    assert fast.binding[0][0] == "velocity of HEAD_JOINT0" and fast.binding[0][1] > 0.95
    # with a 20 rad/s^2 cap: the trapezoid, length / v + v / a (0.1 rad to reach 2 rad/s, 0.4 s cruising)
    capped = time_optimal(robot, path, stance, limits=PaceLimits(accel_cap=20.0, grid_step=0.01))
    assert capped.duration == pytest.approx(1.0 / v + v / 20.0, rel=0.01)
    shares = dict(capped.binding)
    assert shares["velocity of HEAD_JOINT0"] == pytest.approx(0.4 / 0.6, abs=0.03)
    assert shares["acceleration cap"] == pytest.approx(0.2 / 0.6, abs=0.03)
    # the stamps are the configurations' own, from rest, strictly increasing
    assert capped.times[0] == 0.0 and np.all(np.diff(capped.times) > 0) and len(capped.times) == len(path)
    # two configurations 0.01 rad apart: bang-bang at the cap, 2 sqrt(length / a) (not a step at rest forever)
    short = time_optimal(robot, _head_turn(robot, q, 0.01, n=2), stance, limits=PaceLimits(accel_cap=40.0))
    assert short.duration == pytest.approx(2.0 * math.sqrt(0.01 / 40.0), rel=0.02)


def test_a_path_whose_friction_binds_takes_the_hand_computed_time(robot, standing):
    """The whole robot translating 10 cm as one rigid body on soles of friction 0.1: the horizontal
    force m a comes from friction alone, each corner's |f_x| <= mu / sqrt(2) f_z, so |a| <= g mu / sqrt(2)
    (no angular momentum, no velocity term on a straight line): bang-bang, T = 2 sqrt(d / a)."""
    q, stance = standing
    mu, d = 0.1, 0.1
    slippery = Stance([replace(c, friction=mu) for c in stance.contacts])
    path = np.repeat(q[None], 51, axis=0)
    path[:, 0] += np.linspace(0.0, d, 51)
    timed = time_optimal(robot, path, slippery, limits=PaceLimits(grid_step=0.002))
    a = 9.81 * mu / math.sqrt(2.0)
    assert timed.duration == pytest.approx(2.0 * math.sqrt(d / a), rel=0.01)
    assert all(name.startswith("friction at ") for name, _ in timed.binding)
    assert sum(share for _, share in timed.binding) == pytest.approx(1.0)
    # 20 % more friction: sqrt(1.2) times faster (the sole edges stay off at this acceleration)
    grippy = Stance([replace(c, friction=1.2 * mu) for c in stance.contacts])
    faster = time_optimal(robot, path, grippy, limits=PaceLimits(grid_step=0.002))
    assert faster.duration == pytest.approx(timed.duration / math.sqrt(1.2), rel=0.01)


def test_comfort_divides_the_stamps_and_is_a_fraction_of_the_optimal_speed(robot, standing):
    q, stance = standing
    path = _head_turn(robot, q, 0.6, n=13)
    full = time_optimal(robot, path, stance)
    slow = time_optimal(robot, path, stance, comfort=0.5)
    assert np.allclose(slow.times, 2.0 * full.times)
    assert slow.optimal_duration == pytest.approx(full.duration)
    for bad in (0, 0.0, -0.2, 1.01, math.nan, math.inf, True, "0.5", None):
        with pytest.raises(ConfigError, match=r"fraction of the time-optimal speed in \(0, 1\]"):
            time_optimal(robot, path, stance, comfort=bad)
    with pytest.raises(ConfigError, match="comfort"):
        PaceOptions(comfort=1.5)
    with pytest.raises(ConfigError, match="timing must be one of"):
        pace_options("fast")
    assert check_comfort(1) == 1.0


def test_a_path_no_timing_makes_feasible_names_the_instant_and_the_binding_limit(robot, standing):
    q, stance = standing
    path = _head_turn(robot, q, 0.4, n=9)
    times = np.linspace(0.0, 2.0, 9)
    # the left sole alone, its support 12 cm outboard of where it is: the centre of mass beside it
    sole = stance["left_foot"]
    outboard = Stance([replace(sole, corners=sole.corners + np.array([0.0, 0.12]))])
    with pytest.raises(InfeasibleError) as info:
        pace_path(robot, path, outboard, times=times, where="step 3 (add right_foot)")
    msg = str(info.value)
    assert msg.startswith("step 3 (add right_foot): no timing makes the path feasible: at path point 0 of ")
    assert "t = 0.00 s of its current timing" in msg
    assert "at left_foot cannot be met at any speed" in msg, msg  # the sole's CoP (or friction), named
    # one hand holding the whole robot: its grasp bound (400 N at 80 %) is less than the robot's weight
    hand = Stance([make_contact(robot, "left_hand", q=q)])
    with pytest.raises(InfeasibleError, match=r"the grasp bound of left_hand \(force [xyz]\) cannot be met"):
        time_optimal(robot, path, hand, where="step 0")
    # the joints' torque limits scaled down to almost nothing
    with pytest.raises(InfeasibleError, match=r"the torque of [A-Z]+_JOINT\d cannot be met at any speed"):
        time_optimal(robot, path, stance, limits=replace(PaceLimits(), torque_scale=0.01), where="step 0")


def test_pace_path_ends_with_the_hold_and_the_quasi_static_law_stays_as_it_was(robot, standing):
    q, stance = standing
    path = _head_turn(robot, q, 0.6, n=13)
    paced = pace_path(robot, path, stance)
    assert len(paced.path) == len(path) + 1 and np.array_equal(paced.path[-1], paced.path[-2])
    assert paced.times[-1] - paced.times[-2] == pytest.approx(DEFAULT_HOLD) and paced.hold == DEFAULT_HOLD
    assert paced.binding.startswith("velocity of HEAD_JOINT0")
    again = pace_path(robot, paced.path, stance, times=paced.times)  # a held path is re-timed without its hold
    assert np.allclose(again.times, paced.times) and len(again.path) == len(paced.path)
    stripped, _, hold = strip_hold(paced.path, paced.times)
    assert len(stripped) == len(path) and hold == pytest.approx(DEFAULT_HOLD)
    old = pace_path(robot, path, stance, options=PaceOptions(timing=QUASI_STATIC))
    assert np.array_equal(old.times, quasi_static_times(robot, path)) and old.hold == 0.0
    assert old.times[-1] > 2 * paced.times[-1]  # the old law is slower than the limits need


def test_a_plan_timed_anew_records_its_timing_and_what_binds(robot):
    from natmo.envs.plans import com_shift_plan
    from natmo.envs.timing import retime
    from natmo.world.terrain import load_terrain

    plan = com_shift_plan(robot, load_terrain("flat"))
    timed = time_plan(plan, robot)
    for before, step in zip(plan.steps, timed.steps, strict=True):
        st = step.stats
        assert st.timing == "toppra" and st.comfort == pytest.approx(0.8) and st.hold == pytest.approx(DEFAULT_HOLD)
        assert st.optimal_duration > 0 and st.binding  # what binds is named
        assert step.duration < before.duration
    new, verdicts = retime(plan, robot, timing="toppra", comfort=0.6)
    assert all(v.feasible and v.factor == 1.0 for v in verdicts)
    assert new.steps[0].stats.comfort == pytest.approx(0.6)
    old, _ = retime(plan, robot, timing="quasi-static")
    assert old.steps[0].stats.timing == "quasi-static" and math.isnan(old.steps[0].stats.comfort)
    with pytest.raises(ConfigError, match="comfort applies to a new timing"):
        retime(plan, robot, timing="plan", comfort=0.5)


def test_the_exact_passes_agree_with_toppra_where_its_solver_gives_up(robot, standing, monkeypatch):
    """natmo's own reachability passes on the polygons (used where toppra's 2-D solver fails on a thin
    polygon) give the friction-bound translation its hand-computed time too."""
    import toppra

    q, stance = standing
    slippery = Stance([replace(c, friction=0.1) for c in stance.contacts])
    path = np.repeat(q[None], 51, axis=0)
    path[:, 0] += np.linspace(0.0, 0.1, 51)
    monkeypatch.setattr(toppra.algorithm.TOPPRA, "compute_parameterization", lambda *a, **k: (None,) * 4)
    timed = time_optimal(robot, path, slippery, limits=PaceLimits(grid_step=0.002))
    assert timed.duration == pytest.approx(2.0 * math.sqrt(0.1 / (9.81 * 0.1 / math.sqrt(2.0))), rel=0.01)


def _crawl_grid():
    """A 1-D path whose last three points have the polygons ``(u, x) = (s̈, ṡ²)`` of ``walk`` seed 8's
    sixth step (a swing's touchdown, points 104-106 of its grid), after four points that allow
    |s̈| <= 40 up to ṡ² = 4: TOPP-RA's forward pass runs into point 5 at the most speed point 4
    allows, and arrives there all but at rest."""
    box = [[-40.0, 0.0], [40.0, 0.0], [40.0, 4.0], [-40.0, 4.0]]
    hulls = [box] * 4 + [
        [[-41.5848, 0.7973], [-14.6873, 0.0], [12.144, 0.0], [6.7328, 0.6451], [-41.5848, 1.0868]],
        [[-11.0536, 0.0], [12.4399, 0.0], [24.8391, 1.6295], [24.8391, 9.17]],
        [[-19.5501, 0.0], [19.7905, 0.0], [49.0263, 0.8106], [49.0263, 0.9821], [25.3463, 0.6988]],
    ]
    grid = np.concatenate([[0.0], np.cumsum([0.02, 0.02, 0.02, 0.02, 0.0208, 0.0227])])
    return _polygon_grid(grid, hulls)


def _polygon_grid(grid, hulls):
    """``(toppra, grid, vlim)`` of a 1-D path ``s -> s`` at ``grid`` whose points have the polygons
    ``hulls`` (vertices ``(u, x)``, in order) as their only constraints."""
    from types import SimpleNamespace

    import toppra

    from natmo.world.pace import _Grid
    from natmo.world.pace_polygons import halfplanes

    grid = np.asarray(grid, dtype=float)
    g = _Grid(toppra.SplineInterpolator(grid, grid[:, None]), grid, grid)
    g.lps = [SimpleNamespace(hull=np.array(h), u_cap=1.0, x_cap=1.0, relaxation=lambda **_: ()) for h in hulls]
    planes = [halfplanes(np.array(h)) for h in hulls]
    width = max(len(h) for _, h in planes)
    g.F, g.G = np.zeros((len(grid), width, 2)), np.ones((len(grid), width))
    for i, (f, h) in enumerate(planes):
        g.F[i, : len(h)], g.G[i, : len(h)] = f, h
    return toppra, g, np.array([[-1e6, 1e6]])


@pytest.mark.parametrize("exact", [False, True], ids=["toppra", "exact passes"])
def test_a_profile_that_would_crawl_into_its_end_keeps_moving(monkeypatch, exact):
    """Arriving at the next-to-last point all but at rest, the time-optimal profile creeps over the last
    interval (a swing's last 2 cm timed in minutes, where the robot fell); timed again with its path
    speed kept up between the ends, every interval is short and the path takes under a second."""
    from natmo.world.pace import CRAWL_INTERVAL, CRAWL_SPEED, _profile, _unhalted

    toppra, g, vlim = _crawl_grid()
    if exact:
        monkeypatch.setattr(toppra.algorithm.TOPPRA, "compute_parameterization", lambda *a, **k: (None,) * 4)
    _, sd, dt = _profile(toppra, g, vlim, "path", None)
    assert dt.max() > 100 * CRAWL_INTERVAL and sd[5] < 1e-3
    _, sd, dt = _unhalted(toppra, g, vlim, "path", None)
    assert dt.max() <= CRAWL_INTERVAL and dt.sum() < 1.0
    assert np.all(sd[1:-1] >= CRAWL_SPEED - 1e-6) and sd[0] == sd[-1] == 0.0
    # the re-timed profile still lies in every point's polygon
    for i in range(len(g.grid) - 1):
        u = (sd[i + 1] ** 2 - sd[i] ** 2) / (2 * (g.grid[i + 1] - g.grid[i]))
        assert np.all(g.F[i] @ np.array([u, sd[i] ** 2]) <= g.G[i] + 1e-6)


def _in_polygons(g, sd) -> bool:
    for i in range(len(g.grid) - 1):
        u = (sd[i + 1] ** 2 - sd[i] ** 2) / (2 * (g.grid[i + 1] - g.grid[i]))
        if not np.all(g.F[i] @ np.array([u, sd[i] ** 2]) <= g.G[i] + 1e-6):
            return False
    return True


def test_a_crawl_that_cannot_keep_the_full_floor_is_timed_at_a_lower_one():
    """``stairs`` seed 11's step onto its first tread (tests/data/crawl_stairs11_step9.json: the 168
    polygons of its path at dec3b0b): the time-optimal profile creeps into its end (a 200 s step, where
    the robot fell), the path cannot keep the full floor's speed at every point, and a lower floor
    times it in seconds, inside every polygon."""
    import json
    from pathlib import Path

    from natmo.world.pace import CRAWL_INTERVAL, _floor, _profile, _unhalted

    data = json.loads((Path(__file__).parent / "data" / "crawl_stairs11_step9.json").read_text())
    toppra, g, vlim = _polygon_grid(data["grid"], data["hulls"])
    _, _, dt = _profile(toppra, g, vlim, "path", None)
    assert dt.max() > 100 * CRAWL_INTERVAL
    try:
        floored = _profile(toppra, g, vlim, "path", None, _floor(g))[2].sum()
    except InfeasibleError:
        floored = np.inf
    assert floored > 100 * CRAWL_INTERVAL  # the full floor does not help
    _, sd, dt = _unhalted(toppra, g, vlim, "path", None)
    assert dt.sum() < 15.0 and sd[0] == sd[-1] == 0.0
    assert _in_polygons(g, sd)
