"""The push: a non-prehensile slide for a drug that offers no grasp, so that the loop can grasp it afterwards.

A long box lying with its long side against a tray wall (or alongside a neighbour) has no collision-free
top-down grasp: the 85 mm stroke only closes across its width, and one finger would have to go down between
the wall and the box. The paper's cell does without a second action (its tray and piles leave the drugs
graspable); the clutter-removal loops of VGN / GIGA (REFERENCE.md) allow non-grasp actions, and this is one.

The action: the closed fingers are lowered onto the drug's top at its most interior mask pixel, pressed
``press_m`` into it (the position-controlled arm then pushes down with a few tens of newtons; the pad /
finger friction of 1.0 against the drug's 0.5 on the tray floor carries it along), dragged ``distance_m``
horizontally away from the walls that block it (or from its nearest neighbour when no wall is near), and
lifted back out of the camera's view of the tray: to the park pose beside the tray (``park_y_m``, on the robot's
side; not in the paper), or with ``park_y_m`` 0 to the capture pose above the box. Then the loop re-perceives,
and the next approach starts from there.

Three trajectories, each through the exact limit check of ``MotionPlanner.plan`` (joints, velocity,
acceleration, the 250 mm/s TCP cap): approach (``MotionPlanner.approach_waypoints``), drag (a straight TCP
line) and back (lift, then the 3-5-3 to the park or the start pose). Retimed (``pipeline.motion.time_optimal``),
the back's end at the park pose flies at the full TCP cap: no drug is near it (``MotionPlanner.among_drugs``).
"""

from __future__ import annotations

import time
import traceback
from dataclasses import asdict, dataclass, field

import cv2
import numpy as np

from .episode_records import Attempt
from .grasp_pose import (
    GraspPoseError,
    footprint_world,
    pile_top_z,
    pixel_to_world,
    robust_depth,
    tcp_rotation,
)
from .kinematics import pose
from .motion import TimeWindow

# inward normals of the tray walls (world x-y) and which coordinate / sign each wall bounds
WALLS = (("x+", 0, 1.0), ("x-", 0, -1.0), ("y+", 1, 1.0), ("y-", 1, -1.0))


@dataclass
class PushParams:
    """``pipeline.push`` in config (metres)."""

    enabled: bool = True
    distance_m: float = 0.05  # drag length (shortened so the fingers stay inside the tray walls)
    min_distance_m: float = 0.015  # a shorter possible drag is not tried
    press_m: float = 0.005  # finger tips this far below the drug's top seen in the depth (noisy) at the press
    tip_below_tcp_m: float = 0.01  # finger tips below the TCP (the pad centre): conf/robot/gripper.yaml
    finger_half_m: float = 0.02  # half the closed fingers' footprint (20 x 20 mm) plus 10 mm
    wall_zone_m: float = 0.05  # walls nearer than this to the drug's footprint set the direction
    lift_m: float = 0.04  # straight up after the drag
    # not in the paper: back to a park pose beside the tray, TCP at this world y (the robot's side of the tray,
    # out of the camera's view of the tray floor), at the drag end's x and ``park_height_m`` above the floor, for
    # the next capture: nearer than the place pose above the box; 0 = back to the start pose (above the box)
    park_y_m: float = 0.0
    park_height_m: float = 0.10
    max_per_episode: int = 10
    max_per_target: int = 2  # pushes of one drug before it counts as impossible
    # learned instances have no simulator id: True counts their pushes per class (``push_key``); False leaves
    # them to ``max_per_episode`` (measured: True lost 0.6 pt of declutter for 6 fewer pushes in 50 episodes)
    limit_learned_by_class: bool = False
    # not in the paper: without limit_learned_by_class, a learned instance whose footprint centre lies within this
    # of an earlier pushed one of its class counts as that drug for max_per_target (a push that did not move it
    # leaves it there); 0 = learned instances limited only by max_per_episode
    same_drug_m: float = 0.02
    min_move_m: float = 0.01  # the push "moved" the drug when its centre moved this far (judged by the sim)
    # not in the paper: when no drug marked on top (the simulator's ``on_top``, oracle perception) can be pushed,
    # the covered ones are tried, best-ranked first: a tilted box resting on another may count as covered where
    # its lower edge meets the drug below, and a stack may leave none on top; False = on-top drugs only
    covered_fallback: bool = True

    @classmethod
    def from_config(cls, cfg) -> PushParams:
        cfg = dict(cfg or {})
        from datasets.errors import ConfigError

        fields = cls.__dataclass_fields__
        bad = sorted(set(cfg) - set(fields))
        if bad:
            raise ConfigError(f"pipeline.push: unknown key(s) {bad}; known: {sorted(fields)}")
        cast = {k: {"bool": bool, "int": int}.get(fields[k].type, float) for k in fields}
        return cls(**{k: cast[k](v) for k, v in cfg.items()})


@dataclass
class PushAction:
    """Which drug to push, where to press and where to drag (world frame)."""

    index: int  # into Perception.instances
    group_id: int | None
    class_name: str
    contact_world: np.ndarray  # (3,) on the drug's top
    direction: np.ndarray  # (2,) unit, horizontal
    distance_m: float
    why: str  # what blocks it (walls and their gaps, or the neighbour)
    centre_world: np.ndarray | None = None  # (2,) the footprint's centre (x, y): where ``push_key`` finds it again


@dataclass
class PushPlan:
    approach: object
    drag: object
    back: object
    waypoints: dict[str, np.ndarray] = field(default_factory=dict)
    plan_wall_s: dict[str, float] = field(default_factory=dict)
    durations: dict[str, float] = field(default_factory=dict)


def _drag_room(c: np.ndarray, d: np.ndarray, half: np.ndarray) -> float:
    """How far the closed fingers can move from ``c`` along ``d`` staying within ``half`` of the tray centre."""
    room = np.inf
    for k in range(2):
        if abs(d[k]) > 1e-9:
            room = min(room, (half[k] - np.sign(d[k]) * c[k]) / abs(d[k]))
    return float(room)


def push_key(inst, by_class: bool = True, centre_world=None) -> object:
    """Which drug ``max_per_target`` counts pushes of: the simulator's instance id where the perception has one
    (oracle); learned instances carry none: their class with ``by_class`` (two blocked drugs of one class share
    the count), else their class and footprint centre where given (``pushes_of`` finds it again within
    ``same_drug_m``), else None (not limited per drug, only ``max_per_episode``)."""
    if inst.group_id is not None:
        return inst.group_id
    if by_class:
        return ("class", inst.class_name)
    if centre_world is not None:
        return ("at", inst.class_name, *np.round(np.asarray(centre_world, float)[:2], 4).tolist())
    return None


def pushes_of(key, tries: dict, same_drug_m: float) -> int:
    """How many pushes ``tries`` holds of the drug ``key`` names: for a place key (``push_key``'s "at"), of
    every pushed drug of its class whose centre lay within ``same_drug_m`` of it (0: none)."""
    if key is None:
        return 0
    if not (isinstance(key, tuple) and key[0] == "at"):
        return tries.get(key, 0)
    if same_drug_m <= 0:
        return 0
    return sum(n for k, n in tries.items() if isinstance(k, tuple) and k[0] == "at" and k[1] == key[1]
               and np.hypot(k[2] - key[2], k[3] - key[3]) <= same_drug_m + 1e-9)


def choose_push(p, tray_size_m, params: PushParams, tries: dict | None = None) -> PushAction | None:
    """The best-ranked on-top drug of the perception ``p`` (none of which offers a grasp) that can be pushed:
    pressed on its interior (the ridge of the mask's distance transform, nearest its centroid) and dragged away
    from the walls within ``wall_zone_m`` of its footprint (weighted by how near they are), or away from its
    nearest neighbour; then, with ``covered_fallback``, the drugs marked covered (``on_top`` False). ``tries``:
    ``push_key`` -> pushes so far (``max_per_target`` of them rule a drug out). None when no drug can be pushed."""
    if tray_size_m is None:
        return None
    tries = tries or {}
    half_tray = np.asarray(tray_size_m, float) / 2
    frame = p.frame
    centres = {}
    feet = {}
    for k, inst in enumerate(p.instances):
        pts = footprint_world(inst.mask, frame.depth_m, frame.K, frame.T_world_cam)
        if len(pts):
            feet[k], centres[k] = pts, pts[:, :2].mean(axis=0)
    covered = [k for k in p.ranking if p.instances[k].on_top is False]
    order = [k for k in p.ranking if k not in covered] + (covered if params.covered_fallback else [])
    for k in order:
        inst = p.instances[k]
        if k not in feet:
            continue
        key = push_key(inst, params.limit_learned_by_class, centres[k])
        if pushes_of(key, tries, params.same_drug_m) >= params.max_per_target:
            continue
        pts = feet[k]
        lo, hi = pts[:, :2].min(axis=0), pts[:, :2].max(axis=0)
        direction, why = np.zeros(2), []
        for name, axis, sign in WALLS:
            gap = half_tray[axis] - (hi[axis] if sign > 0 else -lo[axis])
            if gap < params.wall_zone_m:
                direction[axis] -= sign * (params.wall_zone_m - gap)
                why.append(f"wall {name} {1000 * max(gap, 0.0):.0f} mm")
        if np.linalg.norm(direction) < 1e-9:
            others = [j for j in centres if j != k]
            if others:
                j = min(others, key=lambda j: np.linalg.norm(centres[j] - centres[k]))
                direction = centres[k] - centres[j]
                why.append(f"beside {p.instances[j].class_name}")
            else:
                direction = -centres[k]
                why.append("to the tray centre")
        if np.linalg.norm(direction) < 1e-9:
            continue
        direction = direction / np.linalg.norm(direction)
        dist = cv2.distanceTransform(inst.mask.astype(np.uint8), cv2.DIST_L2, 3)
        ys, xs = np.nonzero(dist >= 0.8 * dist.max())  # the interior ridge; its pixel nearest the centroid
        ms = np.argwhere(inst.mask).mean(axis=0)
        j = int(np.argmin((ys - ms[0]) ** 2 + (xs - ms[1]) ** 2))
        v, u = ys[j], xs[j]
        try:
            z = robust_depth(frame.depth_m, float(u), float(v), inst.mask, radius_px=5.0, min_valid=5)
        except GraspPoseError:
            continue
        contact = pixel_to_world(float(u), float(v), z, frame.K, frame.T_world_cam)
        half = half_tray - params.finger_half_m
        # the closed fingers must clear the walls: the press point moves off a wall onto the drug's inner part
        # (at most 40 % of its inscribed radius, else the fingers would miss it)
        inner = np.clip(contact[:2], -half, half)
        if np.linalg.norm(inner - contact[:2]) > 0.4 * float(dist.max()) * z / float(frame.K[0, 0]):
            continue
        contact[:2] = inner
        length = min(params.distance_m, _drag_room(contact[:2], direction, half))
        if length < params.min_distance_m:
            continue
        name = f"{inst.class_name}#{inst.group_id}" if inst.group_id is not None else inst.class_name
        return PushAction(k, inst.group_id, inst.class_name, contact, direction, float(length),
                          f"{name}: " + ", ".join(why), centres[k])
    return None


def park_position(motion, end_world, params: PushParams) -> np.ndarray:
    """The TCP position (world) of the park pose after a drag that ended at ``end_world``: its x within the
    tray's x range, y = ``park_y_m``, ``park_height_m`` above the tray floor."""
    half_x = np.inf if motion.tray_half is None else float(motion.tray_half[0])
    return np.array([float(np.clip(end_world[0], -half_x, half_x)), params.park_y_m,
                     motion.floor_z + params.park_height_m])


def park_pose_base(motion, q, params: PushParams) -> np.ndarray | None:
    """Where a failed grasp over the tray recovers to (``episode.recover_to_park``): the park pose
    (``park_position``) at the TCP's x, in its orientation (base frame); None when ``park_y_m`` is 0 or the TCP
    at ``q`` is not over the tray."""
    if not params.park_y_m or not motion.over_tray(q):
        return None
    T = motion.T_world_base @ motion.kin.forward(np.asarray(q, float))
    T[:3, 3] = park_position(motion, T[:3, 3], params)
    return motion.to_base(T)


def plan_push(motion, q_start, action: PushAction, params: PushParams, yaw_rad: float,
              pile_z: float | None = None) -> PushPlan:
    """Approach (closed fingers onto the press point), drag, and back to ``q_start`` (or to the park pose,
    ``park_y_m``); each trajectory through the exact check; with ``pile_z`` (the top of the rest of the pile,
    ``grasp_pose.pile_top_z``) the flattened paths of ``motion.shape_end_ratio`` are tried. Raises IKError / PlanningError."""
    R = tcp_rotation(yaw_rad)
    press_w = pose(action.contact_world + [0.0, 0.0, params.tip_below_tcp_m - params.press_m], R)
    end_w = press_w.copy()
    end_w[:2, 3] += action.direction * action.distance_m
    q_approach, _ = motion.approach_waypoints(q_start, press_w)
    press_b, end_b = motion.to_base(press_w), motion.to_base(end_w)
    q_drag = motion._line(press_b, end_b, q_approach[-1])
    up = motion.T_base_world[:3, :3] @ np.array([0.0, 0.0, 1.0])
    lift_b = end_b.copy()
    lift_b[:3, 3] += up * params.lift_m
    q_lift = motion.ik(lift_b, q_drag[-1])
    if params.park_y_m:
        park_w = pose(park_position(motion, end_w[:3, 3], params), R)
        back_b = motion.to_base(park_w)
    else:
        back_b = motion.kin.forward(np.asarray(q_start, float))
    above_b = back_b.copy()
    above_b[:3, 3] += up * max(motion.p.approach_rise_m, 0.02)
    q_above = motion.ik(above_b, q_lift)
    q_back = motion.ik(back_b, q_above) if params.park_y_m else np.asarray(q_start, float)
    wp = {
        "push_approach": q_approach,
        "drag": q_drag,
        "push_back": np.stack([q_drag[-1], q_lift, q_above, q_back]),
    }
    trajs, walls = {}, {}
    accept = {} if pile_z is None else dict.fromkeys(
        ("push_approach", "push_back"), lambda tr: motion.fingers_clear(tr, params.finger_half_m, pile_z))
    for name, q in wp.items():  # the drag presses on a drug: it keeps the 3-5-3's own, gentler timing
        trajs[name], walls[name] = motion.plan(q, name, retime=name != "drag", accept=accept.get(name))
    return PushPlan(trajs["push_approach"], trajs["drag"], trajs["push_back"], wp, walls,
                    {k: float(t.duration) for k, t in trajs.items()})


def execute_push(runner, a, rec, perception, tries: dict) -> bool:
    """One push attempt of the loop (``inference.episode.EpisodeRunner``) after a perception found nothing to
    grasp: choose, plan, close the jaws, press-drag-back. Fills the attempt ``a`` (kind "push"; success = the
    simulator saw the drug's centre move ``min_move_m``; causes ``push_ik_failure``, ``push_plan_infeasible``,
    ``push_collision``, ``push_tracking``, ``push_no_move``). False when no drug can be pushed (nothing done)."""
    from .kinematics import IKError
    from .planner.planner import PlanningError

    params: PushParams = runner.push
    action = choose_push(perception, runner.pipe.tray_size_m, params, tries)
    if action is None:
        return False
    a.kind, a.target_class, a.target_group = "push", action.class_name, action.group_id
    a.detail = f"{action.why}; press at {np.round(action.contact_world, 3).tolist()}"
    inst = perception.instances[action.index]
    key = push_key(inst, params.limit_learned_by_class, action.centre_world)
    if key is not None:
        tries[key] = tries.get(key, 0) + 1
    robot, motion = runner.robot, runner.motion
    try:
        tray, pile = runner.pipe.tray_size_m, None
        if motion.p.shape_end_ratio != 1.0 and tray is not None:  # the flattened paths are judged against it
            pile = pile_top_z(perception.frame, np.asarray(tray, float) / 2, inst.mask)
        plan = plan_push(motion, robot.state().q, action, params, runner.pipe.reference_yaw(), pile)
    except (IKError, PlanningError) as err:
        a.cause = "push_" + ("ik_failure" if isinstance(err, IKError) else "plan_infeasible")
        a.detail += f"; {err}"
        return True
    a.plan = {k: {"duration_s": plan.durations[k], "plan_wall_s": plan.plan_wall_s[k],
                  "waypoints": np.round(plan.waypoints[k], 6).tolist()} for k in plan.durations}
    rec.event(f"push {action.why}: {1000 * action.distance_m:.0f} mm along {np.round(action.direction, 2).tolist()}")
    a.executed = True
    k = None if action.group_id is None else action.group_id - 1
    if k is None:  # learned perception names no simulator body: the referee takes the drug under the press point
        in_tray = [g - 1 for g in runner.cell.objects_in_tray()]
        if in_tray:
            pos = runner.cell.drug_positions()
            k = min(in_tray, key=lambda i: float(np.linalg.norm(pos[i][:2] - action.contact_world[:2])))
    p0 = runner.cell.drug_positions()[k].copy() if k is not None else None
    # the jaws close at the approach's highest point: closing them at the start (the place pose) would grab a
    # drug in the box
    ap = plan.approach
    t_high = motion.highest_time(ap, 0.0, float(ap.knots[2])) if hasattr(ap, "knots") else 0.0
    parts = [("push_approach", TimeWindow(ap, 0.0, t_high)), ("close", None),
             ("push_approach", TimeWindow(ap, t_high, ap.duration, settle=True)), ("drag", plan.drag),
             ("push_back", plan.back)]
    for name, traj in parts:
        if name == "close":
            getattr(robot, "command_gripper", lambda w: robot.close_gripper())(0.0)
            continue
        if traj.duration < 1e-6:
            continue
        q_now = robot.state().q
        # from where the arm is: pressing on the drug holds the TCP above the press point (the drug does not give
        # way), and the drag leaves it a little off the plan
        if name in ("drag", "push_back") and np.abs(q_now - plan.waypoints[name][0]).max() > 1e-3:
            if name == "drag":
                wp = motion._line(motion.kin.forward(q_now), motion.kin.forward(plan.waypoints[name][-1]), q_now)
            else:
                wp = plan.waypoints[name].copy()
                wp[0] = q_now
            try:
                accept = None
                if name == "push_back" and pile is not None:
                    accept = lambda tr: motion.fingers_clear(tr, params.finger_half_m, pile)  # noqa: E731
                traj, plan.plan_wall_s[name] = motion.plan(wp, name, retime=name != "drag", accept=accept)
            except (PlanningError, IKError) as err:
                a.cause, a.detail = "push_plan_infeasible", a.detail + f"; {err}"
                runner._recover(rec)
                break
        why = a.detail
        if not runner._run(a, rec, name, traj):
            a.cause, a.detail = "push_" + a.cause, f"{why}; {a.detail}"
            runner._recover(rec)
            break
    if p0 is not None:
        moved = float(np.linalg.norm(runner.cell.drug_positions()[k][:2] - p0[:2]))
        a.lift_m = None
        a.detail += f"; moved {1000 * moved:.0f} mm"
        if not a.cause:
            a.success = moved >= params.min_move_m
            a.cause = "" if a.success else "push_no_move"
    return True


def push_attempt(runner, seed, attempts, rec, nothing, tries, sim0) -> bool:
    """A push attempt of the loop (``episode.EpisodeRunner``) after a perception that found nothing to grasp
    (``nothing``: its ``NothingFound``): logged as an attempt line; False when none was made."""
    p = getattr(nothing, "perception", None)
    if not runner.push.enabled or p is None or sum(a.kind == "push" for a in attempts) >= runner.push.max_per_episode:
        return False
    a = Attempt(seed, len(attempts), sim_start_s=runner.cell.sim_time_s - sim0)
    t0, s0 = time.perf_counter(), runner.cell.sim_time_s
    fired0 = dict(runner.faults.fired) if runner.faults is not None else {}
    try:
        if not execute_push(runner, a, rec, p, tries):
            return False
    except Exception as err:  # noqa: BLE001 -- never crash the loop: record, recover, go on
        a.kind, a.cause = "push", f"push_error: {type(err).__name__}: {err}"
        a.detail = traceback.format_exc(limit=8)
        runner._recover(rec)
    a.faults = runner._fired_since(fired0)
    a.sim_time_s, a.wall_s = runner.cell.sim_time_s - s0, time.perf_counter() - t0
    attempts.append(a)
    runner.log({"type": "attempt", **asdict(a)})
    rec.event(f"attempt {a.index}: push {'moved' if a.success else a.cause} {a.detail[:200]}")
    return True


__all__ = [
    "PushAction", "PushParams", "PushPlan", "choose_push", "execute_push", "park_pose_base", "park_position",
    "plan_push", "push_attempt", "push_key", "pushes_of",
]
