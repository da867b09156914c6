"""inference.pipeline + inference.motion: perception stages, grasp choice, IK and checked 3-5-3 pick motions."""

import numpy as np
import pytest
from fake_cell import FakeCell

from inference.pipeline import NothingFound, _pick_oracle_grasp
from inference.planner.constraints import check
from inference.planner.retime import check_trajectory
from inference.run import build_pipeline, load_config
from inference.selection import Instance


@pytest.fixture
def setup():
    cell = FakeCell([("Amo", 0.05, 0.02, 0.3), ("Hyd", -0.12, -0.05, 1.0)])
    return cell, build_pipeline(load_config(["perception=oracle"]), cell, cell.layout)


def test_pick_motions_pass_the_exact_check_with_the_tcp_cap(setup):
    cell, pipe = setup
    p = pipe.perceive()
    target, _ = pipe.choose_target(p)
    m = pipe.motion
    assert m.planner.tcp is not None and m.planner.limits.tcp_speed == pytest.approx(0.25)
    T = m.grasp_pose_world(target.grasp3d.T_world_tcp)
    plan = m.pick(cell.q, T)
    assert m.p.time_optimal  # the default: the 3-5-3 paths retimed (test_planner_retime.py)
    for traj in (plan.approach, plan.transfer, plan.retreat):
        rep = check_trajectory(traj, m.limits, m.planner.tcp)
        assert rep.ok and rep.max_tcp_speed <= 0.25 * (1 + 1e-9)
    # the approach ends at the grasp, the transfer at the drop-in pose above the box
    assert np.allclose(m.T_world_base @ m.kin.forward(plan.waypoints["approach"][-1]), T, atol=1e-6)
    place = m.T_world_base @ m.kin.forward(plan.waypoints["transfer"][-1])
    assert cell.layout.box.contains(np.r_[place[:2, 3], 0.01], margin_m=0.05)
    assert place[2, 3] >= cell.layout.box.centre_world[2] + cell.layout.place_height_m - 1e-9
    # the TCP rises >= 5 cm above the grasp on the way (the loop judges the lift at the highest point)
    tr = plan.transfer
    t_high = m.highest_time(tr, tr.knots[1], tr.knots[2])
    assert (m.T_world_base @ m.kin.forward(tr.sample([t_high])[0][0]))[2, 3] >= T[2, 3] + 0.05
    # the descent (last cubic of the approach) runs along a joint line: nearly straight down
    t = np.linspace(plan.approach.knots[2], plan.approach.duration, 50)
    xy = (m.T_world_base @ m.kin.forward(plan.approach.sample(t)[0]))[:, :2, 3]
    assert np.abs(xy - T[:2, 3]).max() < 0.01


def test_knot_leads_shorten_the_transfer_and_fall_back_to_vertical_knots(setup):
    """Leads move the lift-off toward the box and the set-down back toward the tray (no upward bulge of the
    quintic); a plan that would not rise ``min_rise_m`` above the grasp falls back to the vertical knots."""
    import dataclasses

    from inference.kinematics import pose, top_down

    cell, pipe = setup
    m = pipe.motion
    T = m.grasp_pose_world(pose([0.0, 0.0, 0.03], top_down(0.3)))  # a 5 cm drug in the middle of the tray
    # the 3-5-3 timing; slot 0 of the corners order is the box's far corner, where a lead stays inside the box
    m.p = dataclasses.replace(m.p, lift_lead_m=0.0, set_down_lead_m=0.0, time_optimal=False, slot_order="corners")
    vertical = m.pick(cell.q, T, drug_size_m=0.05)
    m.p = dataclasses.replace(m.p, lift_lead_m=0.02, set_down_lead_m=0.04)
    led = m.pick(cell.q, T, drug_size_m=0.05)
    assert led.transfer.duration < 0.85 * vertical.transfer.duration  # measured 3.28 s against 4.48 s
    for traj in (led.approach, led.transfer):
        assert check(traj, m.limits, m.planner.tcp).ok
    assert m._drug_clears_rims(led.transfer, 0.04, 0.035)
    assert m._rise(led.transfer) - T[2, 3] >= m.p.min_rise_m
    lift = led.poses_base["lift"][:3, 3] - m.to_base(T)[:3, 3]
    assert np.hypot(lift[0], lift[1]) == pytest.approx(0.02, abs=1e-6)
    # nothing with leads rises 2 m: the last try, the vertical knots at the conservative heights, is taken
    m.p = dataclasses.replace(m.p, min_rise_m=2.0)
    fallback = m.pick(cell.q, T, drug_size_m=0.05)
    lift = fallback.poses_base["lift"][:3, 3] - m.to_base(T)[:3, 3]
    assert np.hypot(lift[0], lift[1]) < 1e-6 and lift[2] > 0



def test_mixed_knot_heights_find_a_faster_transfer_over_a_pile_in_the_box(setup):
    """``motion.mixed_heights``: with drugs recorded in the box (``pipeline.box_packing``) the transfer also tries
    the lift-off low and the set-down over the pile (and the reverse): a superset of the tries, so never slower,
    and here faster (measured 3.03 s against 3.44 s), within the limits."""
    import dataclasses

    from inference.kinematics import pose, top_down

    cell, pipe = setup
    m = pipe.motion
    assert m.packer is not None and m.p.mixed_heights  # the default
    m.p = dataclasses.replace(m.p, mixed_heights=False)
    T = m.grasp_pose_world(pose([0.0, 0.0, 0.03], top_down(0.3)))
    for _ in range(4):  # four drugs 6 cm tall along the upstream wall
        m.packer.record(m.packer.choose(m.place_axis_world(T), 0.05, 0.10), 0.06)
    spot = m.packer.choose(m.place_axis_world(T), 0.05, 0.10)
    plain = m.pick(cell.q, T, drug_size_m=0.1, spot=spot)
    m.p = dataclasses.replace(m.p, mixed_heights=True)
    mixed = m.pick(cell.q, T, drug_size_m=0.1, spot=spot)
    assert mixed.transfer.duration < plain.transfer.duration - 0.1
    assert check_trajectory(mixed.transfer, m.limits, m.planner.tcp).ok
    hang = min(T[2, 3] - m.floor_z + 0.01, 0.1)  # as ``pick`` reckons the drug below the TCP
    place_xy = (m.T_world_base @ mixed.poses_base["place"])[:2, 3]
    assert m._drug_clears_rims(mixed.transfer, hang, 0.06, place_xy=place_xy)
    lift = mixed.poses_base["lift"][2, 3] - m.to_base(T)[2, 3]
    set_down = mixed.poses_base["set_down"][2, 3] - mixed.poses_base["place"][2, 3]
    assert lift == pytest.approx(m.p.lift_m) and set_down > m.p.set_down_m + 0.01  # the mixed pair


def test_the_lift_off_may_have_its_own_cap_and_the_set_down_keeps_the_end_cap(setup):
    """``motion.lift_off_speed_m_s``: the transfer's first segment (the lift-off, the drug in the jaws) is capped at
    this TCP speed instead of ``end_speed_m_s``; the set-down keeps ``end_speed_m_s`` and the path its ends."""
    import dataclasses

    from inference.kinematics import pose, top_down

    cell, pipe = setup
    m = pipe.motion
    saved = m.p
    T = m.grasp_pose_world(pose([0.0, 0.0, 0.03], top_down(0.3)))

    def tcp_speed(traj, t0, t1):
        t = np.linspace(t0, t1, 200)
        P = (m.T_world_base @ m.kin.forward(traj.sample(t)[0]))[:, :3, 3]
        return float(np.max(np.linalg.norm(np.diff(P, axis=0), axis=1) / np.diff(t)))

    try:
        m.p = dataclasses.replace(saved, end_speed_m_s=0.15, lift_off_speed_m_s=0.0)
        same = m.pick(cell.q, T).transfer
        m.p = dataclasses.replace(saved, end_speed_m_s=0.15, lift_off_speed_m_s=0.05)
        slow = m.pick(cell.q, T).transfer
    finally:
        m.p = saved
    assert slow.duration > same.duration + 0.05
    assert check_trajectory(slow, m.limits, m.planner.tcp).ok
    assert tcp_speed(slow, 0.0, slow.knots[1]) <= 0.05 * 1.02 < tcp_speed(same, 0.0, same.knots[1])
    assert tcp_speed(slow, slow.knots[2], slow.duration) <= 0.15 * 1.02
    np.testing.assert_allclose(slow.sample([slow.duration])[0], same.sample([same.duration])[0], atol=1e-9)


def test_the_rise_out_of_the_box_after_a_release_may_fly_faster_than_the_descent(setup):
    """``motion.box_exit_speed_m_s``: an approach that starts in the box caps its first segment (the rise out of
    it, jaws open) at this TCP speed instead of ``end_speed_m_s``; the descent onto the drug keeps the slow cap
    and the path ends at the same grasp."""
    import dataclasses

    from inference.kinematics import pose, top_down

    cell, pipe = setup
    m = pipe.motion
    end = m.p.end_speed_m_s
    assert m.p.time_optimal and 0 < end < 0.25 and m.p.box_exit_speed_m_s == 0.25
    m.p = dataclasses.replace(m.p, box_exit_speed_m_s=0.0)  # 0: the end_speed_m_s cap
    T = m.grasp_pose_world(pose([0.0, 0.0, 0.03], top_down(0.3)))
    q_box = m.pick(cell.q, T).waypoints["transfer"][-1]  # the place pose: approaches start there
    assert m.in_box(q_box) and not m.in_box(m.ik(m.to_base(T), q_box))

    def tcp_speed(traj, t0, t1):  # the TCP's highest speed over [t0, t1], by finite differences
        t = np.linspace(t0, t1, 200)
        P = (m.T_world_base @ m.kin.forward(traj.sample(t)[0]))[:, :3, 3]
        return float(np.max(np.linalg.norm(np.diff(P, axis=0), axis=1) / np.diff(t)))

    slow = m.pick(q_box, T).approach
    m.p = dataclasses.replace(m.p, box_exit_speed_m_s=0.25)
    fast = m.pick(q_box, T).approach
    assert fast.duration < slow.duration - 0.05
    assert check_trajectory(fast, m.limits, m.planner.tcp).ok
    assert tcp_speed(slow, 0.0, slow.knots[1]) <= end * 1.02 < tcp_speed(fast, 0.0, fast.knots[1])
    for traj in (slow, fast):  # the descent onto the drug keeps its cap
        assert tcp_speed(traj, traj.knots[2], traj.duration) <= end * 1.02
    np.testing.assert_allclose(fast.sample([fast.duration])[0], slow.sample([slow.duration])[0], atol=1e-9)


def test_time_optimal_pick_flies_the_same_paths_faster_within_the_limits(setup):
    """``motion.time_optimal``: every motion of a pick is its 3-5-3 path retimed (``planner.retime``), shorter,
    with the certified check passed; the grasp and place poses do not change."""
    import dataclasses

    from inference.planner.retime import Retimed, check_retimed

    cell, pipe = setup
    m = pipe.motion
    p = pipe.perceive()
    target, _ = pipe.choose_target(p)
    T = m.grasp_pose_world(target.grasp3d.T_world_tcp)
    m.p = dataclasses.replace(m.p, time_optimal=False)
    paper = m.pick(cell.q, T)
    m.p = dataclasses.replace(m.p, time_optimal=True)
    fast = m.pick(cell.q, T)
    for name in ("approach", "transfer"):
        a, b = getattr(paper, name), getattr(fast, name)
        assert isinstance(b, Retimed) and check_retimed(b, m.limits, m.planner.tcp).ok
        assert b.duration < 0.8 * a.duration  # measured 35-45 % shorter
        np.testing.assert_allclose(b.sample([b.duration])[0], a.sample([a.duration])[0], atol=1e-9)
    assert fast.retreat.duration == paper.retreat.duration  # a hold (retreat_m = 0) stays a hold

def test_flattened_paths_are_faster_and_keep_the_fingers_clear(setup):
    """``motion.shape_end_ratio``: the 3-5-3 through the same waypoints with longer end segments bulges less. A
    pick takes it where it is faster and its fingers (or the hanging drug) clear the rims and the rest of the
    pile (``grasp_pose.pile_top_z``); the descent onto the drug stays vertical. Without the pile's height the
    planner's own path is kept, and a pile higher than the flattened path keeps it too."""
    import dataclasses

    from inference.grasp_pose import pile_top_z
    from inference.kinematics import pose, top_down
    from inference.motion import APPROACH_REACH_M

    cell, pipe = setup
    m = pipe.motion
    p = pipe.perceive()
    target, _ = pipe.choose_target(p)
    pile = pile_top_z(p.frame, np.asarray(pipe.tray_size_m) / 2, target.instance.mask)
    everything = pile_top_z(p.frame, np.asarray(pipe.tray_size_m) / 2)
    assert 0.0 < pile <= everything < 0.1  # the other drug is seen, the target is left out
    T = m.grasp_pose_world(target.grasp3d.T_world_tcp)
    q_box = m.pick(cell.q, T).waypoints["transfer"][-1]  # the place pose: approaches start there
    m.p = dataclasses.replace(m.p, shape_end_ratio=3.0)
    own = m.pick(q_box, T)
    flat = m.pick(q_box, T, pile_top_z=pile)
    assert flat.approach.duration < 0.95 * own.approach.duration
    assert flat.transfer.duration <= own.transfer.duration
    assert m._rise(flat.approach) < m._rise(own.approach) - 0.05  # the apex of the TCP path flattened
    assert m.fingers_clear(flat.approach, APPROACH_REACH_M, pile)
    assert not m.fingers_clear(flat.approach, APPROACH_REACH_M, pile + 0.1)
    assert m.pick(q_box, T, pile_top_z=pile + 0.1).approach.duration == pytest.approx(own.approach.duration)
    for name in ("approach", "transfer"):
        a, b = getattr(own, name), getattr(flat, name)
        np.testing.assert_allclose(b.sample([b.duration])[0], a.sample([a.duration])[0], atol=1e-9)
    t = np.linspace(flat.approach.knots[2], flat.approach.duration, 50)
    xy = (m.T_world_base @ m.kin.forward(flat.approach.sample(t)[0]))[:, :2, 3]
    assert np.abs(xy - T[:2, 3]).max() < 0.01
    # from the tray over both walls into the box at 3 cm (below the 4 / 5 cm rims): not clear
    a_b, b_b = m.to_base(pose([-0.15, 0.0, 0.03], top_down(0.3))), m.to_base(pose([-0.40, 0.0, 0.03], top_down(0.3)))
    low = m.planner.plan(m._line(a_b, b_b, m.ik(a_b, q_box)))
    assert m.fingers_clear(low, 0.02, 0.0) is False


def test_selection_and_exclusion(setup):
    cell, pipe = setup
    p = pipe.perceive(exclude=lambda inst: inst.class_name == "Amo")
    assert [i.class_name for i in p.instances] == ["Hyd"]
    with pytest.raises(NothingFound):
        pipe.perceive(exclude=lambda inst: True)


def test_oracle_grasp_prefers_collision_free():
    m = np.zeros((20, 20), bool)
    m[5:15, 5:15] = True
    g_bad = {"center_px": [10, 10], "angle_rad": 0.0, "width_px": 8, "collision_free": False, "on_top": True}
    g_ok = {"center_px": [12, 10], "angle_rad": 1.0, "width_px": 8, "collision_free": True, "on_top": True}
    g = _pick_oracle_grasp(Instance(m, "Amo", grasps=[g_bad, g_ok]))
    assert g.center_px == (12.0, 10.0)
    assert _pick_oracle_grasp(Instance(m, "Amo", grasps=[g_bad])) is None
    assert _pick_oracle_grasp(Instance(m, "Amo")) is None


def test_learned_perception_without_models_is_a_clear_error(tmp_path):
    cell = FakeCell([("Amo", 0.0, 0.0, 0.0)])
    cfg = load_config(["perception=learned", f"pipeline.models.dir={tmp_path}"])
    with pytest.raises(ValueError, match="models.segmenter .*not found|model card"):
        build_pipeline(cfg, cell, cell.layout)


def test_unknown_stage_values_are_rejected():
    cell = FakeCell([("Amo", 0.0, 0.0, 0.0)])
    with pytest.raises(ValueError, match="sr.where"):
        build_pipeline(load_config(["pipeline.stages.sr.where=middle"]), cell, cell.layout)
    with pytest.raises(ValueError, match="selection.method"):
        build_pipeline(load_config(["pipeline.selection.method=best"]), cell, cell.layout)


def test_end_cap_grasp_of_a_lying_cylinder():
    """A VE (30 x 55 mm) lying along x: the jaws fit its length; a wall beside one end blocks the grasp."""
    from fake_cell import CAM_Z, T_WORLD_CAM, K

    from inference.oracle_grasps import end_cap_grasp
    from sim_datagen.catalog import load_catalog

    ve = {s.short: s for s in load_catalog()}["VE"]
    quat = [np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0]  # cylinder axis (body z) turned onto world x
    pose = {"position_m": [0.0, 0.0, 0.015], "quat_wxyz": quat}
    depth = np.full((480, 640), CAM_Z, np.float32)
    z_top = CAM_Z - 0.03
    mask = np.zeros((480, 640), bool)
    half_u, half_v = int(0.0275 * 615 / z_top), int(0.015 * 615 / z_top)
    mask[240 - half_v : 240 + half_v, 320 - half_u : 320 + half_u] = True
    depth[mask] = z_top
    g = end_cap_grasp(ve, pose, mask, depth, K, T_WORLD_CAM)
    assert g["mode"] == "end_cap" and g["collision_free"] and abs(g["width_m"] - 0.055) < 1e-9
    assert min(g["angle_rad"], np.pi - g["angle_rad"]) < 1e-6  # jaws close along the image u axis
    blocked = depth.copy()
    blocked[:, 320 + half_u + 3 :] = CAM_Z - 0.04  # a 40 mm wall right beside the end cap
    assert not end_cap_grasp(ve, pose, mask, blocked, K, T_WORLD_CAM)["collision_free"]
    upright = {"position_m": [0.0, 0.0, 0.0275], "quat_wxyz": [1.0, 0.0, 0.0, 0.0]}
    assert end_cap_grasp(ve, upright, mask, depth, K, T_WORLD_CAM) is None


def test_grasp_beside_the_tray_wall_is_not_tried(setup):
    from inference.grasp_pose import Grasp3D

    _, pipe = setup
    pipe.tray_size_m = (0.46, 0.34)
    T = np.eye(4)
    T[:3, :3] = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])  # jaws close along world x
    for x, near in ((0.0, False), (0.23 - 0.03, True)):
        T[:3, 3] = [x, 0.0, 0.02]
        g3 = Grasp3D(T[:3, 3].copy(), 0.0, 0.04, 0.6, T.copy())
        assert bool(pipe._near_wall(g3)) == near


def test_a_grasp_above_a_lying_cylinders_equator_is_not_tried(setup):
    """Yun (35 mm diameter, 75 mm long) lying: the finger tips must reach within 3 mm of its equator."""
    from inference.grasp_pose import Grasp3D

    _, pipe = setup
    inst = Instance(np.ones((4, 4), bool), "Yun", 1.0)

    def g3(insertion, width=0.035, top=0.035):
        return Grasp3D(np.zeros(3), 0.0, width + 0.006, 0.6, np.eye(4), width, np.array([0.0, 0.0, top]), insertion)

    assert "equator" in pipe._above_equator(inst, None, g3(0.012))  # a neighbour kept the tips shallow
    assert pipe._above_equator(inst, None, g3(0.016)) == ""
    assert pipe._above_equator(inst, None, g3(0.012, width=0.075)) == ""  # an end-cap grasp
    assert pipe._above_equator(inst, None, g3(0.012, top=0.075)) == ""  # standing upright
    assert pipe._above_equator(Instance(inst.mask, "Amo", 1.0), None, g3(0.005)) == ""  # a box


def test_shallow_and_repeated_grasps_are_not_tried():
    from types import SimpleNamespace

    from inference.pipeline import Pipeline, _failed_before

    g3 = SimpleNamespace(position_world=np.array([0.1, 0.0, 0.05]), yaw_rad=0.1, insertion_m=0.002)
    same = SimpleNamespace(position_world=np.array([0.105, 0.0, 0.05]), yaw_rad=0.1 + np.pi)  # a half turn
    other = SimpleNamespace(position_world=np.array([0.1, 0.0, 0.05]), yaw_rad=0.1 + np.pi / 2)
    assert _failed_before(g3, [same]) and not _failed_before(g3, [other]) and not _failed_before(g3, [])
    pipe = SimpleNamespace(min_insertion_m=0.005)
    assert "something under a finger" in Pipeline._too_shallow(pipe, g3)
    g3.insertion_m = 0.01
    assert Pipeline._too_shallow(pipe, g3) == ""
