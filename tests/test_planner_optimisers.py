"""PSO / IPSO / exact optimisers and the Planner: known answers, feasibility of every returned plan, config."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from datasets.errors import ConfigError
from inference.kinematics import UR5
from inference.planner.constraints import BatchEvaluator, check
from inference.planner.exact import ExactOptimum
from inference.planner.ipso import ImprovedPSO, logistic_sequence, tent_step
from inference.planner.limits import Limits
from inference.planner.planner import Planner, PlanningError, build_optimiser, load_config
from inference.planner.problems import Cell, fixed_problem, random_problems
from inference.planner.pso import ParticleSwarm
from inference.planner.trajectory353 import Trajectory


def test_exact_reproduces_the_reference_optimum():
    q, limits = fixed_problem()
    res = ExactOptimum().optimise(BatchEvaluator(q, limits))
    assert res.total_time == pytest.approx(2.9194, abs=1e-4)  # REFERENCE.md
    assert res.durations[1] == pytest.approx(1.2600, abs=2e-3)
    report = check(Planner(ExactOptimum(), limits).plan(q), limits)
    assert report.ok
    binding = np.flatnonzero(report.max_acceleration > limits.acceleration * (1 - 1e-6))
    assert set(binding) == {2, 5}  # "acceleration binds on joints 3 and 6"


@pytest.mark.parametrize("cls", [ParticleSwarm, ImprovedPSO])
@pytest.mark.parametrize("constraint", ["penalty", "repair"])
def test_swarms_reach_the_reference_optimum(cls, constraint):
    q, limits = fixed_problem()
    res = cls(constraint=constraint).optimise(BatchEvaluator(q, limits), np.random.default_rng(0))
    assert res.total_time == pytest.approx(2.91936, rel=1e-3)
    assert np.all(np.diff(res.curve) <= 0)  # best-so-far curve
    assert check(Trajectory.from_durations(res.durations, q), limits).ok


def test_known_answer_single_joint_rest_to_rest():
    """θ0 = θ1, θ2 = θ3: only the quintic moves, so the optimum pushes t1, t3 to the lower bound and
    t2* = max(15Δ / (8 v), sqrt(10Δ / (√3 a))): T* = 2 lo + t2* for the swarms with the penalty (bounds hold),
    t2* (1 + 2 lo / hi) with repair (the ratio is what counts), t2* (1 + 2 e^-R) for exact."""
    delta, v, a, lo = 1.0, 1.0, 2.0, 0.05
    q = np.array([[0.0], [0.0], [delta], [delta]])
    limits = Limits.build(1, v, a, -5.0, 5.0)
    t2 = max(15 * delta / (8 * v), np.sqrt(10 * delta / (np.sqrt(3) * a)))
    ev = BatchEvaluator(q, limits)
    for cls in (ParticleSwarm, ImprovedPSO):
        penalty = cls(bounds=(lo, 5.0), constraint="penalty").optimise(ev, np.random.default_rng(1))
        assert penalty.total_time == pytest.approx(2 * lo + t2, rel=1e-3)
        repair = cls(bounds=(lo, 5.0), constraint="repair").optimise(ev, np.random.default_rng(1))
        assert repair.total_time == pytest.approx(t2 * (1 + 2 * lo / 5.0), rel=1e-3)
    R = 3.0
    assert ExactOptimum(log_ratio_range=R).optimise(ev).total_time == pytest.approx(
        t2 * (1 + 2 * np.exp(-R)), rel=1e-6
    )


@st.composite
def limited_problems(draw):
    J = draw(st.integers(1, 6))
    q = np.array(draw(st.lists(st.floats(-1.5, 1.5), min_size=4 * J, max_size=4 * J))).reshape(4, J)
    v = np.array(draw(st.lists(st.floats(1.5, 4.0), min_size=J, max_size=J)))  # optimum inside the swarm's
    a = np.array(draw(st.lists(st.floats(1.0, 8.0), min_size=J, max_size=J)))  # bounds of 0.05..5 s
    return q, Limits.build(J, v, a, -50.0, 50.0)


@settings(max_examples=15, deadline=None, derandomize=True)
@given(limited_problems(), st.sampled_from(["pso", "ipso", "exact"]))
def test_returned_plan_never_violates_a_limit(problem, name):
    q, limits = problem
    swarm = {"n_particles": 10, "n_iterations": 15}
    planner = Planner(build_optimiser(name, swarm, {}, {}), limits)
    traj = planner.plan(q)
    report = check(traj, limits)
    assert report.ok, report.violations
    _, vel, acc = traj.sample(np.linspace(0, traj.duration, 5001))
    assert np.all(np.abs(vel) <= limits.velocity * (1 + 1e-9))
    assert np.all(np.abs(acc) <= limits.acceleration * (1 + 1e-9))
    np.testing.assert_allclose(traj.sample([0.0, traj.duration])[0], q[[0, 3]], atol=1e-9)


def test_tcp_cap_is_enforced_through_forward_kinematics():
    kin = UR5.with_tool_offset([0, 0, 0.15])
    limits_free = Limits.ur5()
    q = random_problems(1, 3, kin, limits_free, Cell())[0][0]
    free = Planner(ExactOptimum(), limits_free, kin).plan(q)
    capped_limits = Limits.ur5(tcp_speed=0.25)
    planner = Planner(ExactOptimum(), capped_limits, kin)
    traj = planner.plan(q)
    assert traj.duration > free.duration  # 250 mm/s binds for a tray-to-box move
    t = np.linspace(0, traj.duration, 20001)
    pos, vel, _ = traj.sample(t)
    speed = kin.tcp_speed(pos, vel)
    assert speed.max() <= 0.25 * (1 + 1e-3)
    assert check(traj, capped_limits, planner.tcp).ok


def test_unreachable_tcp_cap_and_position_limits_get_clear_errors():
    kin = UR5()
    q = random_problems(1, 0, kin, Limits.ur5(), Cell())[0][0]
    with pytest.raises(PlanningError, match="TCP cap .* unreachable"):
        Planner(ExactOptimum(), Limits.ur5(tcp_speed=1e-4), kin, max_duration=60.0).plan(q)
    with pytest.raises(ConfigError, match="TCP cap needs the 6-joint UR5"):
        Planner(ExactOptimum(), Limits.build(2, 1, 1, -3, 3, tcp_speed=0.25))
    out_and_back = np.array([[0.0], [1.0], [1.0], [0.0]])
    tight = Limits.build(1, 100.0, 100.0, -0.01, 1.0 + 1e-9)  # the quintic must overshoot 1.0
    with pytest.raises(ValueError, match="position limits"):
        Planner(ExactOptimum(), tight).plan(out_and_back)


def test_config_defaults_are_the_paper_values_and_parts_switch_off():
    cfg = load_config("ipso")
    assert cfg.improved.w_max == 0.86 and cfg.improved.w_min == 0.44
    assert cfg.improved.c11 == 1.3 and cfg.improved.c21 == 1.3 and cfg.improved.tent_phi == 0.6
    assert cfg.swarm.n_particles == 30 and cfg.swarm.n_iterations == 100
    assert cfg.limits.velocity == pytest.approx(np.pi) and cfg.limits.acceleration == pytest.approx(np.pi)
    assert cfg.limits.tcp_speed.cap == 0.25
    planner = Planner.from_config(
        load_config("ipso", ["improved.perturbation=false", "improved.chaotic_init=false"])
    )
    assert isinstance(planner.optimiser, ImprovedPSO)
    assert not planner.optimiser.perturbation and not planner.optimiser.chaotic_init
    for name in ("pso", "exact"):
        assert Planner.from_config(load_config(name)).optimiser.name == name
    with pytest.raises(ConfigError, match="not one of"):
        build_optimiser("sgd")
    with pytest.raises(ConfigError, match="constraint"):
        ParticleSwarm(constraint="ignore")


def test_ipso_schedules_follow_the_paper_equations():
    opt = ImprovedPSO(n_iterations=100)
    w1, c1_1, c2_1 = opt.coefficients(1)
    wN, c1_N, c2_N = opt.coefficients(100)
    assert w1 == pytest.approx(0.86) and wN == pytest.approx(0.44)
    assert c1_1 == pytest.approx(1.3 + np.sin(np.pi / 2 * 0.99)) and c2_1 == pytest.approx(
        1.3 - np.sin(np.pi / 2 * 0.99)
    )
    assert c1_N == pytest.approx(1.3) and c2_N == pytest.approx(1.3)
    rng = np.random.default_rng(0)
    ch = logistic_sequence(30, 3, rng)
    np.testing.assert_allclose(ch[1:], 4 * ch[:-1] * (1 - ch[:-1]))
    x = opt.initial_positions(np.random.default_rng(0))
    assert np.all((x >= opt.lo) & (x <= opt.hi))
    np.testing.assert_allclose(tent_step(np.array([0.3, 0.8]), 0.6), [0.5, 0.5])


def test_ipso_perturbs_stalled_particles():
    q, limits = fixed_problem()
    res = ImprovedPSO().optimise(BatchEvaluator(q, limits), np.random.default_rng(0))
    assert res.perturbed.sum() > 0 and res.perturbed.max() <= 6
    res_off = ImprovedPSO(perturbation=False).optimise(BatchEvaluator(q, limits), np.random.default_rng(0))
    assert res_off.perturbed.sum() == 0
