"""inference.planner.retime: the time-optimal time law along a 3-5-3 path (issue 10, not in the paper)."""

import numpy as np
import pytest

from datasets.errors import ConfigError
from inference.kinematics import UR5
from inference.motion import MotionParams
from inference.planner.constraints import TcpSpeed, check
from inference.planner.exact import ExactOptimum
from inference.planner.limits import Limits
from inference.planner.planner import Planner
from inference.planner.problems import random_problems
from inference.planner.retime import Retimed, check_retimed, retime, retime_checked
from inference.planner.trajectory353 import Trajectory

KIN = UR5.with_tool_offset([0.0, 0.0, 0.10])


def _pick_path(seed: int, tcp_cap: float | None = 0.25):
    limits = Limits.ur5(tcp_speed=tcp_cap)
    q = random_problems(1, seed, KIN, limits)[0][0]
    planner = Planner(ExactOptimum(), limits, KIN)
    return planner.plan(q), limits, planner.tcp


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_retimed_path_is_the_same_path_faster_and_within_every_limit(seed):
    path, limits, tcp = _pick_path(seed)
    traj, report = retime_checked(path, limits, tcp)
    assert isinstance(traj, Retimed) and report.ok
    assert traj.duration < 0.9 * path.duration  # measured: 30-45 % shorter on pick motions
    t = np.linspace(0.0, traj.duration, 20001)
    q, qd, qdd = traj.sample(t)
    # the same geometric path: every sample is the 3-5-3 at the time law's s(t), and it passes the waypoints
    s, _, _ = traj.path_time(t)
    np.testing.assert_allclose(q, path.sample(s)[0], atol=1e-12)
    np.testing.assert_allclose(traj.sample(traj.knots)[0], path.waypoints, atol=1e-9)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-9)  # rest to rest
    # the velocity is the derivative of the position (the chain rule is right)
    np.testing.assert_allclose(np.gradient(q, t, axis=0)[5:-5], qd[5:-5], atol=2e-3)
    # the certified bounds hold at every dense sample and lie within the limits
    v_bound, a_bound = traj.bounds()
    assert np.all(np.abs(qd).max(axis=0) <= v_bound + 1e-12)
    assert np.all(np.abs(qdd).max(axis=0) <= a_bound + 1e-12)
    assert np.all(v_bound <= limits.velocity * (1 + 1e-9)) and np.all(a_bound <= limits.acceleration * (1 + 1e-9))
    assert tcp.speed_fn(q, qd).max() <= 0.25 * (1 + 1e-9)


def test_single_joint_move_reaches_the_bang_coast_bang_minimum_time():
    """One joint, distance D, limits v and a: the minimum rest-to-rest time is D / v + v / a (D > v² / a);
    the retimed 3-5-3 path of that move comes within the planning margin (2 %) and the grid's error."""
    D, v, a = 2.0, 1.0, 2.0
    q = np.array([[0.0], [0.1], [1.9], [D]])
    limits = Limits.build(1, v, a, -5.0, 5.0)
    path = Planner(ExactOptimum(), limits).plan(q)
    traj, report = retime_checked(path, limits)
    assert report.ok
    t_min = D / v + v / a
    assert t_min <= traj.duration < 1.04 * t_min < path.duration


def test_a_violating_time_law_is_caught_and_scaled_until_it_passes():
    path, limits, tcp = _pick_path(0)
    traj = retime(path, limits, tcp, margin=0.0)
    fast = traj.scaled(0.8)  # 25 % over the velocity, 56 % over the acceleration limits
    report = check_retimed(fast, limits, tcp)
    assert not report.ok and report.scale > 1.2
    assert any("acceleration" in v for v in report.violations)
    slowed, again = retime_checked(path, limits, tcp, margin=-0.05)  # planned outside the limits on purpose
    assert again.ok and slowed.duration > traj.duration


def test_a_hold_is_returned_as_it_is():
    q = np.zeros((4, 6))
    limits = Limits.ur5()
    hold = Trajectory.from_durations([1e-3, 1e-3, 1e-3], q)
    traj, report = retime_checked(hold, limits)
    assert traj is hold and report.ok and report.scale == check(hold, limits).scale == 0.0


def test_the_switch_is_config_and_rejects_a_non_boolean():
    assert MotionParams().time_optimal is False  # the paper's timing unless asked for
    assert MotionParams.from_config({"time_optimal": True}).time_optimal is True
    with pytest.raises(ConfigError, match="time_optimal"):
        MotionParams.from_config({"time_optimal": "yes"})


def test_tcp_speed_bound_scales_with_the_time_law():
    path, limits, tcp = _pick_path(1)
    traj, _ = retime_checked(path, limits, tcp)
    slow = traj.scaled(2.0)
    report = check_retimed(slow, limits, TcpSpeed(tcp.cap, tcp.speed_fn))
    assert report.ok and report.max_tcp_speed == pytest.approx(check_retimed(traj, limits, tcp).max_tcp_speed / 2, rel=1e-3)


def test_end_speed_slows_only_the_first_and_last_segment():
    path, limits, tcp = _pick_path(2)
    full, _ = retime_checked(path, limits, tcp)
    gentle, report = retime_checked(path, limits, tcp, end_speed=0.1)
    assert report.ok and full.duration < gentle.duration < path.duration
    k = gentle.knots
    for t0, t1 in ((0.0, k[1]), (k[2], k[3])):
        t = np.linspace(t0, t1, 2001)
        q, qd, _ = gentle.sample(t)
        assert tcp.speed_fn(q, qd).max() <= 0.1 * (1 + 1e-2)  # between grid points within the grid's error
    q, qd, _ = gentle.sample(np.linspace(k[1], k[2], 2001))
    assert tcp.speed_fn(q, qd).max() > 0.2  # the middle still flies near the 250 mm/s cap


def test_end_speed_pair_caps_each_end_on_its_own():
    """(first, last): the motion into a park pose beside the tray keeps the slow lift-off off the drug and
    flies its end at the full cap."""
    path, limits, tcp = _pick_path(2)
    both, _ = retime_checked(path, limits, tcp, end_speed=0.1)
    first_only, report = retime_checked(path, limits, tcp, end_speed=(0.1, None))
    assert report.ok and first_only.duration < both.duration
    k = first_only.knots
    q, qd, _ = first_only.sample(np.linspace(0.0, k[1], 2001))
    assert tcp.speed_fn(q, qd).max() <= 0.1 * (1 + 1e-2)
    q, qd, _ = first_only.sample(np.linspace(k[2], k[3], 2001))
    assert tcp.speed_fn(q, qd).max() > 0.1 * 1.2
    same, _ = retime_checked(path, limits, tcp, end_speed=(0.1, 0.1))
    np.testing.assert_allclose(same.t, both.t)
