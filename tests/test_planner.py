"""3-5-3 trajectory and exact limit checks: property tests, known answers, bad input."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from datasets.errors import ConfigError
from inference.planner.constraints import BatchEvaluator, check
from inference.planner.limits import Limits
from inference.planner.polyroots import cubic_roots, max_abs_on_unit, range_on_unit, unit_cubic_candidates
from inference.planner.trajectory353 import (
    Trajectory,
    build_system,
    closed_form_coefficients,
    piecewise_position_hull,
    solve_coefficients,
)

SETTINGS = settings(max_examples=25, deadline=None, derandomize=True)


@st.composite
def problems(draw, max_joints=6):
    J = draw(st.integers(1, max_joints))
    q = np.array(draw(st.lists(st.floats(-3.0, 3.0), min_size=4 * J, max_size=4 * J))).reshape(4, J)
    t = np.array(draw(st.lists(st.floats(0.1, 3.0), min_size=3, max_size=3)))
    return q, t


def _dense_maxima(traj, n=20001):
    times = np.sort(np.concatenate([np.linspace(0, traj.duration, n), traj.knots, traj.knots - 1e-12]))
    _, v, a = traj.sample(times)
    return np.abs(v).max(axis=0), np.abs(a).max(axis=0)


@SETTINGS
@given(problems())
def test_boundary_conditions_and_junction_continuity(problem):
    q, t = problem
    traj = Trajectory.from_durations(t, q)
    segs = traj.local_coefficients()  # a_k in local time
    ends = []
    for a, dur in zip(segs, t):
        k = np.arange(a.shape[1])
        p1 = (a * dur**k).sum(axis=1)
        v1 = (a[:, 1:] * k[1:] * dur ** (k[1:] - 1)).sum(axis=1)
        a1 = (a[:, 2:] * k[2:] * (k[2:] - 1) * dur ** (k[2:] - 2)).sum(axis=1)
        ends.append((a[:, 0], a[:, 1], 2 * a[:, 2], p1, v1, a1))
    # 1e-9 relative to each quantity's natural scale: rad, rad / t_min, rad / t_min²
    qs = 1.0 + np.abs(q).max()
    tp, tv, ta = 1e-9 * qs, 1e-9 * qs / t.min(), 1e-9 * qs / t.min() ** 2
    (p0, v0, acc0, *_), (_, _, _, p3, v3, acc3) = ends[0], ends[2]
    np.testing.assert_allclose(p0, q[0], rtol=0, atol=tp)
    np.testing.assert_allclose(v0, 0, rtol=0, atol=tv)
    np.testing.assert_allclose(acc0, 0, rtol=0, atol=ta)
    np.testing.assert_allclose(p3, q[3], rtol=0, atol=tp)
    np.testing.assert_allclose(v3, 0, rtol=0, atol=tv)
    np.testing.assert_allclose(acc3, 0, rtol=0, atol=ta)
    for i, point in ((0, q[1]), (1, q[2])):  # junctions: end of segment i == start of segment i+1
        _, _, _, pe, ve, ae = ends[i]
        ps, vs, as_, *_ = ends[i + 1]
        np.testing.assert_allclose(pe, point, rtol=0, atol=tp)
        np.testing.assert_allclose(ps, point, rtol=0, atol=tp)
        np.testing.assert_allclose(ve, vs, rtol=0, atol=tv)
        np.testing.assert_allclose(ae, as_, rtol=0, atol=ta)


@SETTINGS
@given(problems())
def test_exact_maxima_bound_dense_samples_and_batch_agrees(problem):
    q, t = problem
    traj = Trajectory.from_durations(t, q)
    vmax, amax = traj.maxima()
    vs, as_ = _dense_maxima(traj)
    scale_v, scale_a = 1 + vmax.max(), 1 + amax.max()
    assert np.all(vmax >= vs - 1e-9 * scale_v)  # never below a sampled value
    assert np.all(amax >= as_ - 1e-9 * scale_a)
    assert np.all(vmax <= vs + 1e-5 * scale_v)  # and attained (up to the sampling grid)
    assert np.all(amax <= as_ + 1e-4 * scale_a)
    limits = Limits.build(q.shape[1], 1.0, 2.0, -1e3, 1e3)
    k, ok = BatchEvaluator(q, limits)(t[None])
    assert ok[0]
    assert k[0] == pytest.approx(check(traj, limits).scale, rel=1e-9)


@SETTINGS
@given(problems(), st.floats(1.0, 5.0))
def test_scaling_a_feasible_plan_keeps_it_feasible(problem, k):
    q, t = problem
    traj = Trajectory.from_durations(t, q)
    vmax, amax = traj.maxima()
    limits = Limits.build(q.shape[1], vmax * 1.000001 + 1e-9, amax * 1.000001 + 1e-9, -1e3, 1e3)
    assert check(traj, limits).ok
    slow = traj.scaled(k)
    report = check(slow, limits)
    assert report.ok
    np.testing.assert_allclose(report.max_velocity, vmax / k, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(report.max_acceleration, amax / k**2, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(slow.sample([slow.duration])[0][0], q[3], atol=1e-9)


@SETTINGS
@given(problems())
def test_closed_form_coefficients_solve_the_14x14_system(problem):
    q, t = problem
    closed, solved = closed_form_coefficients(t[None], q), solve_coefficients(t[None], q)
    np.testing.assert_allclose(closed, solved, rtol=0, atol=1e-9 * (1 + np.abs(solved).max()))


@SETTINGS
@given(st.lists(st.floats(-10.0, 10.0), min_size=4, max_size=4), st.floats(0.0, 1.0))
def test_unit_cubic_candidates_contain_every_root_in_the_unit_interval(c, root):
    """A cubic with a planted root in [0, 1] (also nearly quadratic: c3 spans 1e-9 .. 10)."""
    c3, c2, c1, _ = c
    for lead in (c3, 1e-9 * np.sign(c3 or 1.0), 1e-5):
        c0 = -(lead * root**3 + c2 * root**2 + c1 * root)
        cand = unit_cubic_candidates(*(np.array([x]) for x in (lead, c2, c1, c0)))[:, 0]
        assert np.all((cand >= 0) & (cand <= 1))
        # the planted root, up to the conditioning of a (near-)double root
        p = lambda s, lead=lead, c0=c0: ((lead * s + c2) * s + c1) * s + c0  # noqa: E731
        near = cand[np.argmin(np.abs(cand - root))]
        assert abs(near - root) <= 1e-7 or abs(p(near)) <= 1e-12 * (abs(lead) + abs(c2) + abs(c1) + 1)


def test_known_answer_rest_to_rest_quintic():
    """θ0 = θ1 and θ2 = θ3: the quintic is the minimum-jerk rest-to-rest profile 10s³ − 15s⁴ + 6s⁵,
    max |v| = 15Δ / (8 t2) at s = 1/2 and max |a| = 10Δ / (√3 t2²) at s = (3 − √3)/6."""
    delta, t2 = 1.3, 0.8
    q = np.array([[0.0], [0.0], [delta], [delta]])
    traj = Trajectory.from_durations([0.5, t2, 0.7], q)
    vmax, amax = traj.maxima()
    assert vmax[0] == pytest.approx(15 * delta / (8 * t2), rel=1e-12)
    assert amax[0] == pytest.approx(10 * delta / (np.sqrt(3) * t2**2), rel=1e-12)


def test_build_system_matches_reference_condition_number():
    cond = np.linalg.cond(build_system(np.array([[0.6, 1.2, 0.6]]))[0])
    assert cond == pytest.approx(4.5e3, rel=0.05)  # REFERENCE.md: cond ≈ 4.5e3


def test_sampling_at_rate_and_outside_the_interval():
    q = np.array([[0.0, 1.0], [0.2, 0.8], [1.0, 0.1], [1.2, 0.0]])
    traj = Trajectory.from_durations([0.5, 1.0, 0.5], q)
    times, pos, vel, acc = traj.sample_at_rate(100.0)
    assert times[0] == 0 and times[-1] == pytest.approx(2.0) and pos.shape == (times.size, 2)
    p, v, a = traj.sample([-1.0, 5.0])
    np.testing.assert_allclose(p, q[[0, 3]], atol=1e-12)
    np.testing.assert_allclose(v, 0, atol=1e-12)
    with pytest.raises(ValueError, match="rate_hz"):
        traj.sample_at_rate(0)


def test_polynomial_roots_and_ranges():
    r = cubic_roots(np.array([1.0]), np.array([-6.0]), np.array([11.0]), np.array([-6.0]))[0]
    np.testing.assert_allclose(np.sort(r), [1, 2, 3], atol=1e-12)
    assert max_abs_on_unit(np.array([0.0, 4.0, -4.0]))[()] == pytest.approx(
        1.0
    )  # 4s − 4s², peak 1 at s = 1/2
    lo, hi = range_on_unit(np.array([0.0, 0.0, 0.0, 2.0, -3.0, 1.0]))
    s = np.linspace(0, 1, 100001)
    p = 2 * s**3 - 3 * s**4 + s**5
    assert lo == pytest.approx(p.min(), abs=1e-12) and hi == pytest.approx(p.max(), abs=1e-9)


@SETTINGS
@given(st.lists(st.floats(-20.0, 20.0), min_size=6, max_size=6), st.booleans())
def test_exact_range_lies_between_the_piecewise_hull_bounds_and_matches_dense_samples(c, cubic):
    c = np.array(c)
    if cubic:  # h1 = θ0 + d s³: a double root of p' at s = 0
        c[[1, 2, 4, 5]] = 0.0
    lo, hi = range_on_unit(c)
    out_lo, out_hi, in_lo, in_hi = piecewise_position_hull(c)
    assert out_lo <= lo + 1e-12 and lo <= in_lo + 1e-12 and in_hi <= hi + 1e-12 and hi <= out_hi + 1e-12
    s = np.linspace(0, 1, 200001)
    p = np.polynomial.polynomial.polyval(s, c)
    scale = 1 + np.abs(c).sum()
    assert lo <= p.min() + 1e-12 * scale and hi >= p.max() - 1e-12 * scale
    assert lo >= p.min() - 1e-8 * scale and hi <= p.max() + 1e-8 * scale


@SETTINGS
@given(problems(max_joints=3), st.floats(0.0, 0.5))
def test_batch_position_and_scale_verdicts_match_the_exact_check(problem, margin):
    """Many duration triples (extreme ratios included) against limits just outside the waypoints:
    the batch's hull / piecewise-hull / exact-range cascade agrees with ``check`` on every triple."""
    q, _ = problem
    J = q.shape[1]
    limits = Limits.build(J, 1.0, 2.0, q.min(axis=0) - margin - 1e-3, q.max(axis=0) + margin + 1e-3)
    t = np.exp(np.random.default_rng(0).uniform(np.log(0.05), np.log(5.0), (64, 3)))
    k, ok = BatchEvaluator(q, limits)(t)
    for i in range(len(t)):
        report = check(Trajectory.from_durations(t[i], q), limits)
        assert ok[i] == (not any("position" in v for v in report.violations))
        assert k[i] == pytest.approx(report.scale, rel=1e-9)


def test_position_overshoot_is_detected_exactly():
    q = np.array([[0.0], [1.0], [1.0], [0.0]])  # out and back: the quintic overshoots 1.0
    limits = Limits.build(1, 100.0, 100.0, -2.0, 1.0 + 1e-6)
    traj = Trajectory.from_durations([0.1, 3.0, 0.1], q)
    report = check(traj, limits)
    assert not report.ok and any("position" in v for v in report.violations)
    assert not BatchEvaluator(q, limits)(np.array([[0.1, 3.0, 0.1]]))[1][0]


# -- bad input ------------------------------------------------------------------------------------
def test_bad_waypoints_get_clear_errors():
    limits = Limits.ur5()
    good = np.zeros((4, 6))
    outside = good.copy()
    outside[2, 1] = 7.0
    with pytest.raises(ValueError, match="waypoint 2 joint 1 .* outside the joint limits"):
        limits.check_waypoints(outside)
    nan = good.copy()
    nan[1, 3] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        limits.check_waypoints(nan)
    with pytest.raises(ValueError, match="wrong joint count 5"):
        limits.check_waypoints(np.zeros((4, 5)))
    with pytest.raises(ValueError, match="expected shape"):
        limits.check_waypoints(np.zeros((3, 6)))


def test_bad_limits_get_clear_errors():
    with pytest.raises(ConfigError, match="velocity: must be > 0"):
        Limits.build(6, 0.0, 1.0, -1.0, 1.0)
    with pytest.raises(ConfigError, match="acceleration: must be > 0"):
        Limits.build(6, 1.0, [1, 1, 0, 1, 1, 1], -1.0, 1.0)
    with pytest.raises(ConfigError, match="unreachable TCP cap"):
        Limits.build(6, 1.0, 1.0, -1.0, 1.0, tcp_speed=0.0)
    with pytest.raises(ConfigError, match="expected 1 or 6 values"):
        Limits.build(6, [1.0, 2.0], 1.0, -1.0, 1.0)
    with pytest.raises(ConfigError, match="finite"):
        Limits.build(6, np.nan, 1.0, -1.0, 1.0)
