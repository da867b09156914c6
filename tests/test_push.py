"""The push (inference.push): a drug with no grasp (a long box against a tray wall) is pressed and dragged off
the wall, then grasped. The choice and the loop's handling run on the kinematic stand-in (tests/fake_cell.py);
the physics of the slide on the MuJoCo cell."""

import numpy as np
import pytest
from fake_cell import FakeCell
from omegaconf import OmegaConf

from datasets.errors import ConfigError
from inference.episode import Attempt, EpisodeRunner
from inference.pipeline import NothingFound
from inference.push import PushParams, choose_push, execute_push, plan_push, push_key, pushes_of
from inference.recording import EpisodeRecorder
from inference.run import build_pipeline, load_config

WALL_Y = 0.17  # tray inner half-width (conf/sim/cell.yaml tray_size_m [0.46, 0.34])


class WallCell(FakeCell):
    """The stand-in with every grasp blocked (as the labels mark a box lying against a wall)."""

    def ground_truth(self):
        out = super().ground_truth()
        for d in out:
            d["grasps"] = [dict(g, collision_free=False) for g in d["grasps"]]
        return out


def _pipe(cell, overrides=()):
    cfg = load_config(["perception=oracle", "record=false", *overrides])
    return cfg, build_pipeline(cfg, cell, cell.layout)


def test_push_drags_a_wall_bound_box_away_from_the_wall():
    cell = WallCell([("Lia", 0.05, WALL_Y - 0.035, 0.0)])  # long side along the +y wall
    cfg, pipe = _pipe(cell)
    p = pipe.perceive()
    with pytest.raises(NothingFound):
        pipe.choose_target(p)
    params = PushParams.from_config(cfg.pipeline.push)
    act = choose_push(p, pipe.tray_size_m, params)
    assert act is not None and act.group_id == 1 and "wall y+" in act.why
    np.testing.assert_allclose(act.direction, [0.0, -1.0], atol=0.05)
    assert act.distance_m == pytest.approx(params.distance_m)
    assert abs(act.contact_world[1]) <= WALL_Y - params.finger_half_m + 1e-9  # the fingers clear the wall
    plan = plan_push(pipe.motion, cell.state().q, act, params, pipe.reference_yaw())
    for name in ("push_approach", "drag", "push_back"):
        assert plan.durations[name] > 0
    # back to the park pose beside the tray (pipeline.push.park_y_m), at the drag end's x, not to the start
    T_back = pipe.motion.T_world_base @ pipe.motion.kin.forward(plan.waypoints["push_back"][-1])
    end_x = act.contact_world[0] + act.direction[0] * act.distance_m
    np.testing.assert_allclose(T_back[:3, 3], [end_x, params.park_y_m, params.park_height_m], atol=1e-6)
    assert params.park_y_m < -WALL_Y
    assert not pipe.motion.among_drugs(plan.waypoints["push_back"][-1])
    assert pipe.motion.among_drugs(plan.waypoints["drag"][-1])
    home = PushParams.from_config({**cfg.pipeline.push, "park_y_m": 0.0})  # 0: back where it started
    plan = plan_push(pipe.motion, cell.state().q, act, home, pipe.reference_yaw())
    np.testing.assert_allclose(plan.waypoints["push_back"][-1], cell.state().q)
    assert choose_push(p, pipe.tray_size_m, params, tries={1: params.max_per_target}) is None
    # learned instances carry no simulator id: with limit_learned_by_class the limit counts by class (push_key)
    for inst in p.instances:
        inst.group_id = None
    by_class = PushParams.from_config({**cfg.pipeline.push, "limit_learned_by_class": True})
    assert not params.limit_learned_by_class and by_class.limit_learned_by_class is True
    full = {1: 2, ("class", "Lia"): 2}
    assert choose_push(p, pipe.tray_size_m, params, tries=full) is not None
    assert choose_push(p, pipe.tray_size_m, by_class, tries={1: 2}) is not None
    assert choose_push(p, pipe.tray_size_m, by_class, tries=full) is None
    # without by_class: a learned drug is known again by its class and footprint centre (same_drug_m)
    act = choose_push(p, pipe.tray_size_m, params)
    here = push_key(p.instances[act.index], False, act.centre_world)
    assert here[:2] == ("at", "Lia") and pushes_of(here, {here: 2}, params.same_drug_m) == 2
    assert choose_push(p, pipe.tray_size_m, params, tries={here: 2}) is None
    moved = ("at", "Lia", here[2] + 0.03, here[3])  # pushed before 3 cm away: another drug
    other = ("at", "Hyd", here[2], here[3])
    assert choose_push(p, pipe.tray_size_m, params, tries={moved: 2, other: 2}) is not None
    off = PushParams.from_config({**cfg.pipeline.push, "same_drug_m": 0.0})
    assert choose_push(p, pipe.tray_size_m, off, tries={here: 2}) is not None
    with pytest.raises(ConfigError, match="pipeline.push"):
        PushParams.from_config({"distanse_m": 0.05})


def test_a_drug_marked_covered_is_pushed_when_no_drug_on_top_can_be():
    """Oracle seeds 72 and 75 (stop 35) ended "nothing graspable" with 5 and 3 drugs left, all marked covered (a
    tilted box resting on the one below counts as covered there); the push then falls back to them."""
    cell = WallCell([("Lia", 0.05, WALL_Y - 0.035, 0.0)])
    cfg, pipe = _pipe(cell)
    p = pipe.perceive()
    for inst in p.instances:
        inst.on_top = False
    params = PushParams.from_config(cfg.pipeline.push)
    assert params.covered_fallback
    act = choose_push(p, pipe.tray_size_m, params)
    assert act is not None and act.group_id == 1 and "wall y+" in act.why
    strict = PushParams.from_config({**cfg.pipeline.push, "covered_fallback": False})
    assert choose_push(p, pipe.tray_size_m, strict) is None
    assert choose_push(p, pipe.tray_size_m, params, tries={1: params.max_per_target}) is None


def _tcp_speed(motion, traj, t0, t1):
    """The TCP's highest speed over [t0, t1] of a trajectory, by finite differences."""
    t = np.linspace(t0, t1, 200)
    P = (motion.T_world_base @ motion.kin.forward(traj.sample(t)[0]))[:, :3, 3]
    return float(np.max(np.linalg.norm(np.diff(P, axis=0), axis=1) / np.diff(t)))


def test_the_push_back_rises_from_the_drag_at_the_empty_rise_cap():
    """``motion.empty_rise_speed_m_s``: the push's way back starts with a straight rise beside the pushed drug
    (closed fingers, nothing held); it flies at this cap instead of ``end_speed_m_s``, and ends at the same park
    pose. The drag and the approach's descent keep the slow cap."""
    import dataclasses

    cell = WallCell([("Lia", 0.05, WALL_Y - 0.035, 0.0)])
    cfg, pipe = _pipe(cell)
    m, params = pipe.motion, PushParams.from_config(cfg.pipeline.push)
    end = m.p.end_speed_m_s
    assert m.p.empty_rise_speed_m_s == pytest.approx(0.25) and 0 < end < 0.25
    act = choose_push(pipe.perceive(), pipe.tray_size_m, params)
    fast = plan_push(m, cell.state().q, act, params, pipe.reference_yaw())
    m.p = dataclasses.replace(m.p, empty_rise_speed_m_s=0.0)  # 0: the end_speed_m_s cap
    slow = plan_push(m, cell.state().q, act, params, pipe.reference_yaw())
    assert fast.back.duration < slow.back.duration - 0.05
    assert _tcp_speed(m, slow.back, 0.0, slow.back.knots[1]) <= end * 1.02 < _tcp_speed(m, fast.back, 0.0, fast.back.knots[1])
    np.testing.assert_allclose(fast.back.sample([fast.back.duration])[0], slow.back.sample([slow.back.duration])[0],
                               atol=1e-9)
    ap = fast.approach
    assert _tcp_speed(m, ap, ap.knots[2], ap.duration) <= end * 1.02
    assert fast.durations["drag"] == pytest.approx(slow.durations["drag"])


def test_loop_pushes_then_gives_up_on_a_drug_that_does_not_move():
    """The stand-in never moves a pushed drug: the loop pushes it max_per_target times, logs each push with its
    cause, and ends with "nothing graspable" -- no crash, no grasp attempt counted."""
    cell = WallCell([("Lia", 0.05, WALL_Y - 0.035, 0.0)])
    cfg, pipe = _pipe(cell)
    log = []
    runner = EpisodeRunner(cell, pipe, OmegaConf.to_container(cfg, resolve=True), log=log.append)
    res = runner.run(0)
    pushes = [a for a in log if a["kind"] == "push"]
    assert len(pushes) == runner.push.max_per_target == res.pushes and res.pushes_moved == 0
    assert all(a["cause"] == "push_no_move" and a["executed"] for a in pushes)
    assert res.end == "nothing_graspable" and res.attempts == 0 and res.loop_errors == 0


def test_a_push_on_an_unnamed_instance_is_judged_on_the_drug_under_the_press_point():
    """Learned perception names no simulator body (group_id None): the referee measures the drug nearest the
    press point, so an unmoved drug is a push_no_move (it once came out as an unjudged push, cause "")."""
    cell = WallCell([("Lia", 0.05, WALL_Y - 0.035, 0.0)])
    cfg, pipe = _pipe(cell)
    seen = pipe.perceive

    def perceive(exclude=None):
        p = seen(exclude)
        for inst in p.instances:
            inst.group_id = None
        return p

    pipe.perceive = perceive
    log = []
    runner = EpisodeRunner(cell, pipe, OmegaConf.to_container(cfg, resolve=True), log=log.append)
    runner.run(0)
    pushes = [a for a in log if a["kind"] == "push"]
    assert pushes and all(a["cause"] == "push_no_move" and "moved 0 mm" in a["detail"] for a in pushes)
    # found again where it was pushed (pipeline.push.same_drug_m): pushed max_per_target times, not
    # max_per_episode (it was pushed 8 times in place on Table 5's learned pile 1, stop 34)
    assert len(pushes) == runner.push.max_per_target < runner.push.max_per_episode


@pytest.mark.parametrize("press_m", [None, 0.015])
def test_push_frees_a_box_on_the_mujoco_cell(press_m):
    """A deep press (15 mm into a rigid box) holds the TCP well above its planned press point: the drag starts
    from where the arm is, not from the plan (it was refused as 0.02 rad off the arm's joints)."""
    pytest.importorskip("mujoco")
    from inference.sim.cell import SimCell

    extra = [] if press_m is None else [f"pipeline.push.press_m={press_m}"]
    cfg = load_config(["perception=oracle", "record=false", "+cell.randomize_look=false", *extra])
    cell = SimCell.from_config(cfg)
    try:
        cell.reset(0, classes=["Lia"])
        hx, hy, hz = cell.placements[0].spec.half_extents_m
        adr = cell.model.joint("drug_1_free").qposadr[0]
        cell.data.qpos[adr : adr + 7] = [0.05, WALL_Y - hy - 0.001, hz, 1, 0, 0, 0]
        cell.data.qvel[:] = 0
        cell.robot.wait(0.5)
        pipe = build_pipeline(cfg, cell, cell.layout)
        runner = EpisodeRunner(cell, pipe, OmegaConf.to_container(cfg, resolve=True))
        p = pipe.perceive()
        with pytest.raises(NothingFound):
            pipe.choose_target(p)
        y0 = cell.drug_positions()[0, 1]
        runner.home = cell.layout.home
        a = Attempt(0, 0)
        assert execute_push(runner, a, EpisodeRecorder(None), p, {})
        assert a.success and a.cause == "", a.detail
        assert y0 - cell.drug_positions()[0, 1] > 0.03  # off the wall
        assert not pipe.motion.among_drugs(cell.robot.state().q)  # at the park pose beside the tray
        target, _ = pipe.choose_target(pipe.perceive())  # seen from there: now it has a collision-free grasp
        assert target.instance.group_id == 1
    finally:
        cell.close()


def test_the_park_pose_leaves_the_tray_floor_in_view():
    """A push ends at the park pose (``pipeline.push.park_y_m``) and the next capture happens there: wherever
    along the tray and at whatever yaw, the arm (open fingers) covers no pixel of the tray floor."""
    pytest.importorskip("mujoco")
    from inference.grasp_pose import tcp_rotation, world_to_pixel
    from inference.kinematics import pose
    from inference.push import park_position
    from inference.sim.cell import SimCell

    cfg = load_config(["perception=oracle", "record=false", "+cell.randomize_look=false"])
    cell = SimCell.from_config(cfg)
    try:
        cell.reset(0, n_drugs=1)
        m = build_pipeline(cfg, cell, cell.layout).motion
        params = PushParams.from_config(cfg.pipeline.push)
        frame = cell.camera.capture()
        sx, sy = cell.params.tray_size_m
        px = [world_to_pixel([x, y, 0.0], frame.K, frame.T_world_cam) for x in (-sx / 2, sx / 2) for y in (-sy / 2, sy / 2)]
        (u0, v0), (u1, v1) = np.min(px, axis=0), np.max(px, axis=0)
        robot_geoms = np.flatnonzero(cell.robot._is_robot)
        assert cell.robot.state().gripper_opening_m > 0.08  # the fingers open: their widest footprint
        for x in (-0.3, -0.1, 0.1, 0.3):  # beyond the tray's x range too: the park pose clips to it
            for yaw in (-1.2, 0.0, 1.2):
                T = pose(park_position(m, [x, 0.0, 0.0], params), tcp_rotation(yaw))
                q = m.ik(m.to_base(T), cell.layout.home)
                assert not m.among_drugs(q)
                cell.robot.set_joints_now(q)
                geom_map, _ = cell.renderer.segment_depth(cell.data)
                on_floor = np.isin(geom_map[int(v0) : int(v1), int(u0) : int(u1)], robot_geoms)
                assert not on_floor.any(), f"the arm at the park pose (x {x}, yaw {yaw}) covers the tray floor"
    finally:
        cell.close()
