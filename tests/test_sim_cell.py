"""The simulated UR5 cell (issue 10, robot half): MJCF kinematics against the DH model, the tracking
controller, one oracle pick, collision reporting, the frame convention and the camera view at home."""

from __future__ import annotations

import numpy as np
import pytest

from datasets.errors import ConfigError
from inference.camera import Camera
from inference.cell_layout import load_layout
from inference.grasp_pose import Grasp2D, grasp_to_world
from inference.kinematics import UR5, IKError, choose_nearest, pose, rot_z, top_down
from inference.planner.limits import Limits
from inference.planner.planner import Planner, load_config
from inference.planner.problems import Cell, random_problems
from inference.robot import Robot

mujoco = pytest.importorskip("mujoco")

from inference.sim.cell import SimCell  # noqa: E402
from inference.sim.controller import QuinticMove  # noqa: E402


@pytest.fixture(scope="module")
def cell():
    c = SimCell.from_config({"cell": {"randomize_look": False, "depth_noise": False}})
    c.reset(0, n_drugs=1)
    yield c
    c.close()


def test_frame_convention_is_the_planner_studys_layout():
    layout = load_layout()
    np.testing.assert_allclose(layout.tray_centre_base, [0.45, 0.0, 0.0], atol=1e-12)
    # the dispensing box right beside the tray's short side (conf/robot/ur5.yaml), clear of the tray's walls
    np.testing.assert_allclose(layout.box_centre_base, [0.45, 0.39, 0.0], atol=1e-12)
    box = layout.box
    assert -0.39 + box.inner_size_m[0] / 2 + box.wall_thickness_m < -(0.46 / 2 + 0.01)
    c = Cell()
    assert c.tray_centre == (0.45, 0.0, 0.0) and c.box_centre == (0.45, 0.39, 0.0)
    # the whole tray floor is reachable top-down at every yaw (IK has a solution within the limits)
    kin = layout.kinematics()
    for x in np.linspace(-0.21, 0.21, 5):
        for y in np.linspace(-0.15, 0.15, 4):
            for yaw in np.deg2rad([-90, -45, 0, 45, 90]):
                T = layout.T_base_world @ pose([x, y, 0.02], top_down(yaw))
                choose_nearest(kin.inverse(T), layout.home)


def test_mjcf_fk_matches_the_dh_model(cell):
    m, d, arm = cell.model, cell.data, cell.arm
    kin_flange, kin_tcp = UR5(), cell.layout.kinematics()
    qadr = [m.joint(j).qposadr[0] for j in arm.joints]
    flange, tcp = m.site(arm.flange_site).id, m.site(arm.tcp_site).id
    gripper_tcp = m.site(cell.gripper_handle.tcp_site).id
    saved = d.qpos.copy()
    rng = np.random.default_rng(0)
    worst = 0.0
    for q in rng.uniform(-2 * np.pi, 2 * np.pi, (200, 6)):
        d.qpos[qadr] = q
        mujoco.mj_kinematics(m, d)
        Tf = cell.T_world_base @ kin_flange.forward(q)
        Tt = cell.T_world_base @ kin_tcp.forward(q)
        worst = max(
            worst, np.abs(d.site_xpos[flange] - Tf[:3, 3]).max(), np.abs(d.site_xpos[tcp] - Tt[:3, 3]).max()
        )
        np.testing.assert_allclose(d.site_xmat[tcp].reshape(3, 3), Tt[:3, :3], atol=1e-9)
        np.testing.assert_allclose(d.site_xpos[gripper_tcp], Tt[:3, 3], atol=1e-9)  # E's TCP = the config's
    d.qpos[:] = saved
    mujoco.mj_forward(m, d)
    assert worst < 1e-6


def test_cell_implements_the_interfaces_and_home_leaves_the_view_clear(cell):
    cell.reset(0, n_drugs=3)
    assert isinstance(cell.camera, Camera) and isinstance(cell.robot, Robot)
    frame = cell.camera.capture()
    frame.check()
    assert frame.rgb.shape == (480, 640, 3) and np.isfinite(frame.depth_m).all()
    np.testing.assert_allclose(frame.T_world_cam[:3, 3], [0, 0, 0.65], atol=1e-9)
    geom_map, _ = cell.renderer.segment_depth(cell.data)
    robot_geoms = np.flatnonzero(cell.robot._is_robot)
    assert not np.isin(geom_map, robot_geoms).any(), "the arm at home is in the camera's view"
    gt = cell.ground_truth()
    assert sorted(g["group_id"] for g in gt) == cell.objects_in_tray() == [1, 2, 3]
    for g in gt:
        assert g["mask"].sum() == g["visible_px"] > 0 and 0 < g["completeness"] <= 1.0
    cell.depth_noise = True  # the D435-like noise: NaN holes, errors of millimetres at 0.6 m
    noisy = cell.camera.capture().depth_m
    cell.depth_noise = False
    valid = np.isfinite(noisy)
    assert 0.0 < 1.0 - valid.mean() < 0.1
    assert np.median(np.abs(noisy[valid] - frame.depth_m[valid])) < 0.005
    state = cell.robot.state()
    np.testing.assert_allclose(state.q, cell.layout.home, atol=1e-3)
    assert state.gripper_opening_m == pytest.approx(cell.gripper_params.stroke_m, abs=1e-3)


@pytest.mark.parametrize("time_optimal", [False, True])
def test_controller_tracks_a_planned_transfer_to_a_millimetre(cell, time_optimal):
    from inference.planner.retime import retime_checked

    cell.reset(1, n_drugs=1)
    layout = cell.layout
    kin = layout.kinematics()
    q = random_problems(1, 4, kin, Limits.ur5())[0][0]
    planner = Planner.from_config(
        load_config("exact", [f"kinematics.tool_offset={list(layout.tool_offset)}"])
    )
    traj = planner.plan(q)
    if time_optimal:  # the retimed path: bang-bang path acceleration, steps in the reference acceleration
        traj = retime_checked(traj, planner.limits, planner.tcp)[0]
    cell.robot.set_joints_now(q[0])
    res = cell.robot.execute(traj)
    assert res.ok, res.reason
    assert res.sim_time_s >= traj.duration
    assert res.max_tcp_error_m < 1e-3
    np.testing.assert_allclose(cell.robot.state().T_base_tcp, kin.forward(q[3]), atol=1e-3)


def test_a_window_continues_from_the_previous_windows_reference_not_the_lagging_arm(cell):
    from inference.motion import TimeWindow

    cell.reset(1, n_drugs=1)
    kin = cell.layout.kinematics()
    q = random_problems(1, 4, kin, Limits.ur5())[0][0]
    planner = Planner.from_config(
        load_config("exact", [f"kinematics.tool_offset={list(cell.layout.tool_offset)}"])
    )
    traj = planner.plan(q)
    robot = cell.robot
    robot.set_joints_now(q[0])
    half = traj.duration / 2
    first = robot.execute(TimeWindow(traj, 0.0, half))
    assert first.ok, first.reason
    assert robot.flowing  # the arm is still moving: the next window goes on from the reference
    # the arm lags its reference by 0.03 rad on the wrist roll (about the tool axis: the TCP does not move);
    # the old check compared the window's start with these measured angles and refused the rest of the move
    cell.data.qpos[robot.tracker.qadr[5]] += 0.03
    rest = robot.execute(TimeWindow(traj, half, traj.duration, settle=True))
    assert rest.ok, rest.reason
    assert not robot.flowing
    np.testing.assert_allclose(robot.state().T_base_tcp, kin.forward(q[3]), atol=1e-3)
    # a continuation that does not start where the previous window's reference ended is still refused
    assert robot.execute(TimeWindow(traj, 0.0, half)).ok is False  # at rest at the goal, not at q[0]
    robot.set_joints_now(q[0])
    assert robot.execute(TimeWindow(traj, 0.0, half)).ok
    res = robot.execute(TimeWindow(traj, half + 0.2, traj.duration, settle=True))
    assert not res.ok and "previous window's last reference" in res.reason


def _ik_near(kin, T_base, ref):
    """IK nearest ``ref`` over both half-turn equivalents of a parallel-jaw grasp."""
    flip = np.eye(4)
    flip[:3, :3] = rot_z(np.pi)
    sols = np.concatenate([kin.inverse(T_base), kin.inverse(T_base @ flip)])
    return choose_nearest(sols, ref, -2 * np.pi, 2 * np.pi)


def test_oracle_pick_of_an_isolated_box(cell):
    cell.reset(2, classes=["Amo"])
    (inst,) = cell.ground_truth()
    frame = cell.camera.capture()
    g = next(g for g in inst["grasps"] if g["collision_free"] and g["on_top"])
    grasp = grasp_to_world(Grasp2D.from_meta(g), frame.depth_m, frame.K, frame.T_world_cam, inst["mask"])
    robot, kin = cell.robot, cell.layout.kinematics()
    T_grasp = cell.layout.T_base_world @ grasp.T_world_tcp
    T_above = cell.layout.T_base_world @ grasp.pregrasp(0.10)
    q_above = _ik_near(kin, T_above, robot.state().q)
    q_grasp = _ik_near(kin, T_grasp, q_above)
    z0 = cell.drug_positions()[0, 2]
    truth = cell.grasp_truth(grasp.T_world_tcp)  # the forensics of an attempt (Attempt.truth): the TCP in the box
    half, local = np.asarray(truth["half_mm"]), np.asarray(truth["tcp_in_drug_mm"])
    assert truth["group"] == inst["group_id"] and truth["outside_mm"] == 0.0 and np.all(np.abs(local) <= half)
    across = int(np.argmax(np.abs(truth["jaw_axis_in_drug"])))  # the jaws close across the box's width, not its length
    assert half[across] == min(half[:2])
    off = grasp.T_world_tcp.copy()
    off[0, 3] += 0.2
    assert cell.grasp_truth(off)["outside_mm"] > 100
    robot.open_gripper(grasp.opening_m)
    for step in (q_above, q_grasp):
        res = robot.move_joints(step)
        assert res.ok, res.reason
    robot.close_gripper()
    res = robot.move_joints(q_above)
    assert res.ok, res.reason
    robot.wait(0.5)
    assert cell.held_object() == inst["group_id"]
    assert cell.drug_positions()[0, 2] - z0 > 0.05  # lifted at least 5 cm between the fingers
    assert cell.objects_in_tray() == []


@pytest.mark.parametrize("jaw_still_m_s", [0.001, 0.005])
def test_a_close_across_a_turned_box_ends_when_the_jaws_stall_and_the_box_turns_in_during_the_lift(
    cell, jaw_still_m_s
):
    """``controller.jaw_still_m_s``: closing 17 deg off the box's axis, the jaws stall on its corners and then
    creep (about 1.5 mm/s) as the box turns between the pads; the close is done when they move slower than the
    setting. At the default (5 mm/s, a real gripper's "object detected") it returns at the stall; at 1 mm/s it
    waits out the creep up to ``jaw_timeout_s``. Either way the lift holds the box, turned in between the pads."""
    assert cell.robot.jaw_still_m_s == pytest.approx(0.005)  # conf/robot/ur5.yaml
    cell.reset(2, classes=["Amo"])
    (inst,) = cell.ground_truth()
    frame = cell.camera.capture()
    g = dict(next(g for g in inst["grasps"] if g["collision_free"] and g["on_top"]))
    g["angle_rad"] += 0.3
    grasp = grasp_to_world(Grasp2D.from_meta(g), frame.depth_m, frame.K, frame.T_world_cam, inst["mask"])
    robot, kin = cell.robot, cell.layout.kinematics()
    q_above = _ik_near(kin, cell.layout.T_base_world @ grasp.pregrasp(0.10), robot.state().q)
    q_grasp = _ik_near(kin, cell.layout.T_base_world @ grasp.T_world_tcp, q_above)
    robot.open_gripper(grasp.opening_m + 0.01)
    for q in (q_above, q_grasp):
        assert robot.move_joints(q).ok
    default = robot.jaw_still_m_s
    robot.jaw_still_m_s = jaw_still_m_s
    try:
        t0 = robot.time_s
        robot.close_gripper()
        took = robot.time_s - t0
    finally:
        robot.jaw_still_m_s = default
    if jaw_still_m_s >= 0.005:
        assert took < 0.3
    else:
        assert took > 0.5
    assert robot.move_joints(q_above).ok
    robot.wait(0.5)
    assert cell.held_object() == inst["group_id"]
    assert robot.state().gripper_opening_m == pytest.approx(0.0495, abs=0.0015)  # turned in: the box's width


def test_arm_collision_with_the_tray_is_reported_not_raised(cell):
    cell.reset(3, n_drugs=1)
    robot, kin = cell.robot, cell.layout.kinematics()
    # TCP 3 cm below the tray floor near a wall: the fingers hit the tray
    T = cell.layout.T_base_world @ pose([0.18, 0.0, -0.03], top_down(0.0))
    q_bad = _ik_near(kin, T, robot.state().q)
    res = robot.move_joints(q_bad)
    assert not res.ok and res.collision is not None and "collision" in res.reason
    assert any(name in res.collision for name in ("tray", "table"))
    assert np.all(np.isfinite(cell.data.qpos))
    back = robot.move_joints(cell.layout.home)  # the cell stays usable
    assert back.ok, back.reason


def test_bad_inputs_get_clear_errors(cell):
    with pytest.raises(ValueError, match="unknown class"):
        cell.reset(0, classes=["Aspirin"])
    bad = cell.robot.move_joints([np.nan] * 6)
    assert not bad.ok and "finite" in bad.reason
    elsewhere = QuinticMove(cell.layout.home + 0.5, cell.layout.home, 1.0)  # does not start at the arm's q
    res = cell.robot.execute(elsewhere)
    assert not res.ok and "away from the arm's current joint angles" in res.reason
    with pytest.raises(ConfigError, match="tool_offset"):
        SimCell.from_config({"robot": {"tool_offset": [0.0, 0.0, 0.15]}})
    with pytest.raises(ConfigError, match="unknown key"):
        load_layout({"bse": {}})
    with pytest.raises(ConfigError, match=r"controller: unknown key\(s\) \['jaw_stil_m_s'\]"):
        load_layout({"controller": {"jaw_stil_m_s": 0.005}})
    with pytest.raises(IKError):
        cell.layout.kinematics().inverse(pose([2.0, 0.0, 0.0], top_down(0.0)))


def test_a_drug_dropped_into_the_box_is_counted_there(cell):
    cell.reset(4, n_drugs=2)
    m, d = cell.model, cell.data
    adr = m.joint("drug_2_free").qposadr[0]
    d.qpos[adr : adr + 3] = np.asarray(cell.layout.box.centre_world) + [0.02, -0.03, 0.10]
    cell.robot.wait(1.0)
    assert cell.objects_in_box() == [2] and cell.objects_in_tray() == [1]
    assert [g["group_id"] for g in cell.ground_truth()] == [1]


def _tray_floor_box_and_robot_geoms(cell):
    """The tray floor's bounding box in the camera image, (u0, v0, u1, v1), and the ids of the robot's geoms."""
    from inference.grasp_pose import world_to_pixel

    frame = cell.camera.capture()
    sx, sy = cell.params.tray_size_m
    corners = [world_to_pixel([x, y, 0.0], frame.K, frame.T_world_cam) for x, y in
               ((-sx / 2, -sy / 2), (sx / 2, -sy / 2), (sx / 2, sy / 2), (-sx / 2, sy / 2))]
    (u0, v0), (u1, v1) = np.min(corners, axis=0), np.max(corners, axis=0)
    return (u0, v0, u1, v1), np.flatnonzero(cell.robot._is_robot)


def test_the_arm_at_every_place_slot_leaves_the_tray_floor_in_view(cell):
    """The capture happens at the place pose (no retreat): with the box beside the tray the arm may reach the
    image edge, never the tray's inner floor (the drugs)."""
    from inference.motion import PLACE_SLOTS
    from inference.run import build_pipeline, load_config

    cell.reset(0, n_drugs=1)
    m = build_pipeline(load_config(["perception=oracle"]), cell, cell.layout).motion
    (u0, v0, u1, v1), robot_geoms = _tray_floor_box_and_robot_geoms(cell)
    for slot in range(len(PLACE_SLOTS)):
        T = m.place_pose_world(pose([0.1, 0.05, 0.015], top_down(0.3)), 0.025, slot)
        cell.robot.set_joints_now(m.ik(m.to_base(T), cell.layout.home))
        geom_map, _ = cell.renderer.segment_depth(cell.data)
        on_floor = np.isin(geom_map[int(v0) : int(v1), int(u0) : int(u1)], robot_geoms)
        assert not on_floor.any(), f"the arm at place slot {slot} covers the tray floor in the camera view"


def test_the_arm_at_the_box_packers_outermost_release_points_leaves_the_tray_floor_in_view(cell):
    """``pipeline.box_packing`` releases anywhere in the box, a small drug up to the walls' margin: the arm there
    (the capture pose) stays off the tray's inner floor in the camera view, as at the fixed slots."""
    from inference.box_packing import Spot
    from inference.run import build_pipeline, load_config

    cell.reset(0, n_drugs=1)
    m = build_pipeline(load_config(["perception=oracle"]), cell, cell.layout).motion
    assert m.packer is not None  # the default
    (u0, v0, u1, v1), robot_geoms = _tray_floor_box_and_robot_geoms(cell)
    p = m.packer
    p.choose([1.0, 0.0], 0.025, 0.05)  # the smallest drug (Niu) reaches furthest
    reach = p.half - p.p.wall_margin_m - 0.0125
    for sx_, sy_ in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
        xy = reach * np.array([sx_, sy_], float)
        over = xy @ p.to_tray_box - p.p.toward_tray_m  # the packer's limit toward the tray
        if over > 0:
            xy -= over * p.to_tray_box
        spot = Spot(p.R @ xy, 0.0, 0.0, np.zeros((4, 2)))
        T = m.place_pose_world(pose([0.1, 0.05, 0.015], top_down(0.3)), 0.025, spot=spot)
        cell.robot.set_joints_now(m.ik(m.to_base(T), cell.layout.home))
        geom_map, _ = cell.renderer.segment_depth(cell.data)
        on_floor = np.isin(geom_map[int(v0) : int(v1), int(u0) : int(u1)], robot_geoms)
        assert not on_floor.any(), f"the arm at the box corner {(sx_, sy_)} covers the tray floor in the camera view"


def test_oracle_grasps_of_a_lone_drug_off_the_image_centre(cell):
    """Off the image centre a drug's side faces, seen in perspective, fill the labels' finger footprints. Grasp
    labels v1 counted them and called a lone box in the open not collision-free; v2 leaves the target's own
    pixels out (sim_datagen.grasps), as the oracle's re-check on the captured depth does
    (inference.oracle_grasps.recheck_footprints): both find its grasps, and only the target's pixels are
    left out (a neighbour in a footprint still blocks)."""
    from inference.oracle_grasps import recheck_footprints
    from inference.run import build_pipeline, load_config

    cell.reset(0, classes=["Amo"])
    hz = cell.placements[0].spec.half_extents_m[2]
    adr = cell.model.joint("drug_1_free").qposadr[0]
    cell.data.qpos[adr : adr + 7] = [0.114, -0.051, hz + 0.001, np.cos(0.64), 0, 0, np.sin(0.64)]
    cell.data.qvel[:] = 0
    cell.robot.wait(0.3)
    (inst,) = cell.ground_truth()
    frame = cell.camera.capture()
    assert inst["grasps"] and all(g["collision_free"] for g in inst["grasps"])
    assert all(recheck_footprints(g, inst["mask"], frame.depth_m, frame.K) for g in inst["grasps"])
    blocked = np.zeros_like(inst["mask"])  # the target's pixels only count as its own
    assert not any(recheck_footprints(g, blocked, frame.depth_m, frame.K) for g in inst["grasps"])
    pipe = build_pipeline(load_config(["perception=oracle"]), cell, cell.layout)
    target, _ = pipe.choose_target(pipe.perceive())
    assert target.instance.group_id == 1


def test_a_guarded_move_stops_on_contact_before_the_tracking_fault(cell):
    """``execute(traj, stop_error_m=...)`` (the set-down "until contact", ``pipeline.motion.set_down_guard_m``):
    pressing the closed fingers down through a drug stops where the TCP lags 5 mm, ok; unguarded, the same
    move ends in a fault (measured: the finger reaches the tray floor)."""
    from inference.sim.controller import QuinticMove

    kin = cell.layout.kinematics()
    for guard in (0.005, None):
        cell.reset(2, classes=["Amo"])
        robot, p = cell.robot, cell.drug_positions()[0]
        robot.close_gripper()
        q_above = _ik_near(kin, cell.layout.T_base_world @ pose([p[0], p[1], p[2] + 0.06], top_down(0.0)),
                           robot.state().q)
        assert robot.move_joints(q_above).ok
        q_press = _ik_near(kin, cell.layout.T_base_world @ pose([p[0], p[1], p[2] - 0.005], top_down(0.0)), q_above)
        res = robot.execute(QuinticMove(q_above, q_press, 1.0), stop_error_m=guard)
        if guard:
            assert res.ok and res.stopped_on_contact and 0.005 < res.max_tcp_error_m < 0.006
            assert (cell.layout.T_world_base @ robot.state().T_base_tcp)[2, 3] > p[2] + 0.005  # held above the drug
        else:
            assert not res.ok and not res.stopped_on_contact


def test_another_mujoco_than_the_measured_one_is_warned(monkeypatch):
    import inference.sim.cell as cell_module

    monkeypatch.setattr(cell_module.mujoco, "__version__", "9.9.9")
    with pytest.warns(UserWarning, match="measured with 4.1.0"):
        SimCell.from_config({})
