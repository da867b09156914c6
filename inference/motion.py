"""Pick-and-place motions of the UR5: TCP poses -> IK -> 3-5-3 trajectories that pass the exact limit check.

One pick is three time-optimal 3-5-3 trajectories (``inference.Planner``; paper, "Framework for robotic arm
trajectory planning"), all in the robot base frame and all checked by ``planner.constraints.check`` (joint
range, velocity, acceleration, the 250 mm/s TCP cap) before they are handed to the robot:

- approach: start (the current pose, above the box) -> a via point at safe height -> pre-grasp (``approach_m``
  above the grasp) -> grasp. The last segment is a cubic along a joint-space line (h3 = θ3 + c (τ − t3)³):
  the descent onto the drug;
- transfer (the paper's): start = grasp, lift-off ``lift_m`` above it, set-down ``set_down_m`` above the
  place pose, goal = place (the drop-in pose above the dispensing box); h1 and h3 are again joint lines. The
  two knots may lead (``lift_lead_m``, ``set_down_lead_m``: moved toward the other end), which keeps the
  quintic from bulging upward; of the plans with and without leads, at the low and the conservative heights,
  the fastest whose hanging drug clears the rims is taken;
- retreat: place -> ``retreat_m`` straight up (collinear waypoints), where the next capture happens.

With ``time_optimal`` (not in the paper) each planned 3-5-3 path keeps its geometry and is flown along its
time-optimal time law (``planner.retime``: TOPP-RA on a grid, limits certified by Bernstein bounds): the 3-5-3's
own timing meets the TCP cap at one instant only, the retimed path runs against a limit almost throughout.

A parallel jaw is symmetric under a half turn, so every pose offers its yaw + 180° IK solutions too, and the
one nearest the previous waypoint is taken (no wrist unwinding).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .box_packing import PLACE_SLOT_ORDERS, PLACE_SLOTS, SLOT_ORDERS  # noqa: F401 (re-exported)
from .kinematics import UR5, IKError, choose_nearest, rot_z
from .motion_params import MotionParams
from .planner.constraints import check
from .planner.planner import Planner, PlanningError
from .planner.retime import Retimed, retime_checked
from .planner.trajectory353 import Trajectory

FLIP = np.diag([-1.0, -1.0, 1.0, 1.0])  # half turn about the TCP z axis
# the open fingers' reach around the TCP (half the 85 mm stroke plus a finger), for ``fingers_clear``
APPROACH_REACH_M = 0.055
# motions that start with a straight rise from among the drugs holding nothing (``empty_rise_speed_m_s``)
EMPTY_RISES = ("push_back", "recovery")
# the fixed release points in the box (``slot_order``, without ``box_packing``): inference.box_packing


def _toward(T_world: np.ndarray, T_world_other: np.ndarray, lead_m: float) -> np.ndarray:
    """``T_world`` moved ``lead_m`` horizontally (world x-y) toward ``T_world_other``'s position."""
    T = np.array(T_world, dtype=float)
    d = (np.asarray(T_world_other, dtype=float)[:3, 3] - T[:3, 3]) * np.array([1.0, 1.0, 0.0])
    n = float(np.linalg.norm(d))
    if lead_m > 0 and n > 1e-9:
        T[:3, 3] += min(lead_m, 0.5 * n) / n * d
    return T


@dataclass
class PickPlan:
    """The three checked trajectories of one pick and what they were planned from."""

    approach: object  # planner Trajectory
    transfer: object
    retreat: object
    waypoints: dict[str, np.ndarray]  # name -> (4, 6) joint waypoints
    poses_base: dict[str, np.ndarray]  # name -> 4x4 TCP pose in the base frame
    plan_wall_s: dict[str, float] = field(default_factory=dict)
    durations: dict[str, float] = field(default_factory=dict)


@dataclass
class TimeWindow:
    """The part [t0, t1] of a trajectory, as a trajectory (``sample``, ``duration``): a thin adapter so the
    loop can act at a time inside a planned motion (the slip fault opens the jaws during the lift)."""

    trajectory: object
    t0: float
    t1: float
    settle: bool = False  # the robot does not stop at t1: the next window goes on from there

    @property
    def duration(self) -> float:
        return self.t1 - self.t0

    def sample(self, times):
        t = np.asarray(times, dtype=float) + self.t0
        q, qd, qdd = self.trajectory.sample(np.clip(t, self.t0, self.t1))
        if self.settle or self.t1 >= self.trajectory.duration:
            past = t > self.t1  # held at the end: at rest
            qd, qdd = np.where(past[:, None], 0.0, qd), np.where(past[:, None], 0.0, qdd)
        return q, qd, qdd

    def sample_at_rate(self, rate_hz: float):
        t = np.arange(0.0, self.duration + 0.5 / rate_hz, 1.0 / rate_hz)
        t[-1] = min(t[-1], self.duration)
        return (t, *self.sample(t))


class MotionPlanner:
    """IK + 3-5-3 planning + the exact check for the pick motions; knows the base pose and the box."""

    def __init__(
        self,
        planner: Planner,
        kinematics: UR5,
        T_world_base: np.ndarray,
        box_place_world,
        box_rim_z: float,
        floor_z: float = 0.0,
        params: MotionParams | None = None,
        place_height_m: float = 0.08,
        tray_rim_z: float = 0.04,
        tray_size_m=None,
        box_inner_m=None,
        box_yaw_rad: float = 0.0,
    ):
        self.planner = planner
        self.kin = kinematics
        self.T_world_base = np.asarray(T_world_base, dtype=float)
        self.T_base_world = np.linalg.inv(self.T_world_base)
        self.box_place_world = np.asarray(box_place_world, dtype=float).reshape(3)
        self.box_rim_z = float(box_rim_z)
        self.floor_z = float(floor_z)
        self.place_height_m = float(
            place_height_m
        )  # TCP above the box floor at the release (conf/robot/ur5.yaml)
        self.tray_rim_z = float(tray_rim_z)
        # the tray's inner floor and the box's inner size (world x-y): with both known, the lift-off and set-down
        # are low wherever the hanging drug's path clears the rims anyway (``_drug_clears_rims``)
        self.tray_half = None if tray_size_m is None else np.asarray(tray_size_m, float) / 2
        self.box_half = None if box_inner_m is None else np.asarray(box_inner_m, float) / 2
        self.box_R = rot_z(box_yaw_rad)[:2, :2]
        self.p = params or MotionParams()
        self.limits = planner.limits
        self.packer = None  # inference.box_packing.BoxPacker: the release points and the pile in the box

    # -- poses --------------------------------------------------------------------------------------
    def to_base(self, T_world: np.ndarray) -> np.ndarray:
        return self.T_base_world @ T_world

    def ik(self, T_base: np.ndarray, reference) -> np.ndarray:
        """The IK solution (either half-turn of the jaw) nearest ``reference``; raises IKError."""
        sols = []
        for T in (T_base, T_base @ FLIP):
            try:
                sols.append(self.kin.inverse(T))
            except IKError:
                continue
        if not sols:
            raise IKError("IK: the pose is out of reach of the UR5 (no real solution)")
        return choose_nearest(
            np.concatenate(sols), reference, self.limits.position_min, self.limits.position_max
        )

    def plan(self, waypoints: np.ndarray, what: str, retime: bool = True, accept=None) -> tuple[object, float]:
        """The planner's trajectory through (4, 6) waypoints, re-checked exactly (with ``time_optimal`` and
        ``retime``: its path retimed, ``planner.retime``); (trajectory, wall s).

        With ``time_optimal`` and ``shape_end_ratio`` != 1 a second path through the same waypoints is tried: the
        3-5-3 with its first and last segment times scaled by that ratio. The segment times fix the path's shape
        (the retiming then replaces its time law), and longer end segments enter the quintic slower, so its bulge
        flattens. The faster of the two is taken when the flattened one passes ``accept(trajectory)`` (the
        caller's clearance check; without one it is not tried)."""
        import time

        t0 = time.perf_counter()
        traj = self.planner.plan(waypoints)
        if self.p.time_optimal and retime:
            v = self.p.end_speed_m_s or None
            ends = [v if self.among_drugs(q) else None for q in (waypoints[0], waypoints[-1])]
            if what in ("approach", "push_approach") and self.p.box_exit_speed_m_s > 0 and self.in_box(waypoints[0]):
                ends[0] = self.p.box_exit_speed_m_s
            if what in EMPTY_RISES and self.p.empty_rise_speed_m_s > 0 and ends[0] is not None:
                ends[0] = self.p.empty_rise_speed_m_s
            if what == "transfer" and self.p.lift_off_speed_m_s > 0 and ends[0] is not None:
                ends[0] = self.p.lift_off_speed_m_s
            ends = tuple(ends)
            traj, report = retime_checked(traj, self.limits, self.planner.tcp, end_speed=ends)
            k = self.p.shape_end_ratio
            if accept is not None and k != 1.0 and isinstance(traj, Retimed):
                d = np.diff(traj.path.knots) * np.array([k, 1.0, k])
                flat, flat_report = retime_checked(
                    Trajectory.from_durations(d, waypoints), self.limits, self.planner.tcp, end_speed=ends
                )
                if flat_report.ok and (flat.duration < traj.duration or not report.ok) and accept(flat):
                    traj, report = flat, flat_report
        else:
            report = check(traj, self.limits, self.planner.tcp)
        wall = time.perf_counter() - t0
        if not report.ok:
            raise PlanningError(f"{what}: the planned trajectory fails the exact check: {report.violations}")
        return traj, wall

    def fingers_clear(self, traj, reach_m: float, pile_top_z: float, hang_m: float | None = None,
                      n: int = 96) -> bool:
        """The clearance check of a flattened path (``plan(accept=...)``): outside the vertical columns at its
        two ends (``reach_m`` around the start's and the end's TCP, where the lift-off / rise and the descent /
        set-down run), the lowest point carried -- the finger tips (``tip_clearance_m`` below the TCP) or a
        drug hanging ``hang_m`` below it -- keeps ``rim_clearance_m`` above the tray wall and the box rim, and
        above ``pile_top_z`` (``grasp_pose.pile_top_z``) over the tray. The drugs in the box are not seen, so
        the path does not go lower than the rim over the box either. False when the footprints are unknown."""
        if self.tray_half is None or self.box_half is None:
            return False
        t = np.linspace(0.0, traj.duration, n)
        P = (self.T_world_base @ self.kin.forward(traj.sample(t)[0]))[:, :3, 3]
        low = P[:, 2] - (self.p.tip_clearance_m if hang_m is None else hang_m)
        ends = P[[0, -1], :2]
        free = np.min(np.linalg.norm(P[:, None, :2] - ends[None], axis=2), axis=1) > reach_m
        floor = np.full(n, max(self.tray_rim_z, self.box_rim_z))
        over_tray = np.all(np.abs(P[:, :2]) <= self.tray_half + reach_m, axis=1)
        floor[over_tray] = np.maximum(floor[over_tray], pile_top_z)
        return bool(np.all(low[free] >= floor[free] + self.p.rim_clearance_m))

    def over_tray(self, q, margin_m: float = 0.02) -> bool:
        """Is the TCP at ``q`` over the tray's inner floor (``margin_m`` beyond it)? False when it is unknown."""
        if self.tray_half is None:
            return False
        p = (self.T_world_base @ self.kin.forward(np.asarray(q, dtype=float)))[:2, 3]
        return bool(np.all(np.abs(p) <= self.tray_half + margin_m))

    def in_box(self, q, margin_m: float = 0.02) -> bool:
        """Is the TCP at ``q`` over the box's inner floor (``margin_m`` beyond it)? False when it is unknown."""
        if self.box_half is None:
            return False
        p = (self.T_world_base @ self.kin.forward(np.asarray(q, dtype=float)))[:2, 3]
        return bool(np.all(np.abs(self.box_R.T @ (p - self.box_place_world[:2])) <= self.box_half + margin_m))

    def among_drugs(self, q, margin_m: float = 0.02) -> bool:
        """Is the TCP at ``q`` over the tray's or the box's inner floor (``margin_m`` beyond it), where the
        fingers may be among the drugs? True when either footprint is unknown."""
        if self.tray_half is None or self.box_half is None:
            return True
        return self.over_tray(q, margin_m) or self.in_box(q, margin_m)

    def _line(self, T_from: np.ndarray, T_to: np.ndarray, q_from) -> np.ndarray:
        """Four joint waypoints on the straight TCP line T_from -> T_to (positions at 0, 1/3, 2/3, 1)."""
        qs, ref = [], np.asarray(q_from, dtype=float)
        for s in (0.0, 1 / 3, 2 / 3, 1.0):
            T = T_from.copy()
            T[:3, 3] = (1 - s) * T_from[:3, 3] + s * T_to[:3, 3]
            ref = ref if s == 0.0 else self.ik(T, ref)
            qs.append(ref)
        return np.asarray(qs)

    def place_slots(self) -> np.ndarray:
        """(9, 2) release offsets in the box (world x-y, units of ``slot_pitch_m``) in the order they are used;
        ``near_first`` turned so that its first row faces the tray."""
        order = self.p.slot_order
        if order == "corners":
            return PLACE_SLOTS
        if order == "downstream_last":
            return PLACE_SLOTS[np.argsort(np.round(PLACE_SLOTS @ self.arrival_direction(), 9), kind="stable")]
        slots = PLACE_SLOT_ORDERS[order]
        to_tray = -self.box_place_world[:2]  # the tray floor's centre is the world origin
        a = float(np.arctan2(to_tray[1], to_tray[0]))
        R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        return np.round(slots @ R.T, 9)

    def arrival_direction(self) -> np.ndarray:
        """The unit world x-y direction a transfer from the tray (the world origin) moves in as it enters the
        box: the tangent, at the box centre, of the circle about the robot base that the swing follows."""
        base = self.T_world_base[:2, 3]
        r, t = self.box_place_world[:2] - base, -base  # base -> box, base -> tray centre
        sense = 1.0 if t[0] * r[1] - t[1] * r[0] >= 0 else -1.0  # counter-clockwise from tray to box: +1
        d = sense * np.array([-r[1], r[0]])
        return d / np.linalg.norm(d)

    def place_pose_world(self, T_world_grasp: np.ndarray, hang_m: float, slot: int = 0, spot=None) -> np.ndarray:
        """The release pose in the box: the yaw turned with the base (no wrist turn), the TCP ``place_height_m``
        above the box floor, higher where the hanging drug needs it (its bottom ``place_clearance_m`` up). With a
        ``spot`` (``box_packing.Spot``) at its point, turned by its turn, above the pile there; else at ``slot``."""
        g_b = self.to_base(T_world_grasp)
        place_b = self.T_base_world @ np.r_[self.box_place_world, 1.0]
        turn = np.arctan2(place_b[1], place_b[0]) - np.arctan2(g_b[1, 3], g_b[0, 3])
        T = np.eye(4)
        T[:3, :3] = self.T_world_base[:3, :3] @ rot_z(turn) @ g_b[:3, :3]
        support = 0.0
        if spot is not None:
            T[:3, :3] = rot_z(spot.turn_rad) @ T[:3, :3]
            (dx, dy), support = spot.offset_world, spot.support_m
        else:
            slots = self.place_slots()
            dx, dy = slots[slot % len(slots)] * self.p.slot_pitch_m
        z = self.box_place_world[2] + max(self.place_height_m, support + hang_m + self.p.place_clearance_m)
        T[:3, 3] = [self.box_place_world[0] + dx, self.box_place_world[1] + dy, z]
        return T

    def place_axis_world(self, T_world_grasp: np.ndarray) -> np.ndarray:
        """(2,) the jaw-closing line (world x-y) at the release, before any turn of a ``box_packing.Spot``."""
        return self.place_pose_world(T_world_grasp, 0.0)[:2, 0]

    def box_top_z(self) -> float:
        """The box's rim, or the pile recorded in it (``packer``) where that stands higher (world z)."""
        pile = self.packer.max_top() if self.packer is not None else 0.0
        return max(self.box_rim_z, float(self.box_place_world[2]) + pile)

    def grasp_pose_world(self, T_world_tcp: np.ndarray) -> np.ndarray:
        """The TCP at the grasp (``grasp_to_world``'s pose), never lower than ``tip_clearance_m`` above the floor."""
        T = np.array(T_world_tcp, dtype=float)
        T[2, 3] = max(T[2, 3], self.floor_z + self.p.tip_clearance_m)
        return T

    # -- plans --------------------------------------------------------------------------------------
    def pick(
        self, q_start, T_world_grasp: np.ndarray, drug_size_m: float | None = None, slot: int = 0,
        pile_top_z: float | None = None, spot=None,
    ) -> PickPlan:
        """Approach, transfer and retreat for a grasp pose (world, TCP top-down); ``drug_size_m``: the drug's
        largest dimension (how far it can hang below the TCP); ``slot``: where in the box (``PLACE_SLOTS``);
        ``pile_top_z``: the top of the rest of the pile (``grasp_pose.pile_top_z``), without which the
        flattened paths (``shape_end_ratio``) are not tried; ``spot``: the release point of ``packer`` (then not
        ``slot``), the hanging drug kept above the box's recorded pile. Raises IKError / PlanningError."""
        q_start = np.asarray(q_start, dtype=float)
        up = lambda T, dz: T @ np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, -dz], [0, 0, 0, 1.0]])  # noqa: E731
        # TCP z points down, so "up" in the world is -z of the TCP for a top-down pose
        hang = max(T_world_grasp[2, 3] - self.floor_z, 0.0) + 0.01  # the drug below the TCP, at most
        if drug_size_m is not None:
            hang = min(hang, float(drug_size_m))
        g_w = T_world_grasp
        clear = hang + self.p.rim_clearance_m
        place_w = self.place_pose_world(g_w, hang, slot, spot)
        # the conservative heights: the drug's bottom over the tray wall at lift-off, over the box rim (or the pile
        # recorded in the box, where higher) at set-down
        high = (
            max(self.p.lift_m, self.tray_rim_z + clear - g_w[2, 3]),
            max(self.p.set_down_m, self.box_top_z() + clear - place_w[2, 3]),
        )
        low = (self.p.lift_m, self.p.set_down_m)
        q_approach, (start_b, via_b, pre_b) = self.approach_waypoints(q_start, g_w)
        q_grasp = q_approach[-1]
        g_b, place_b = self.to_base(g_w), self.to_base(place_w)
        reach = 0.07 if drug_size_m is None else 0.5 * float(drug_size_m) + 0.01
        known = self.tray_half is not None and self.box_half is not None
        # the knots tried: low / conservative heights, each with the leads and vertical; the fastest plan whose
        # hanging drug clears the rims and that rises min_rise_m is taken, else the old fallback (high, vertical)
        leads = (self.p.lift_lead_m, self.p.set_down_lead_m)
        heights = [low, high] if known and low != high else [high]
        if len(heights) == 2 and self.p.mixed_heights:  # the mixed ones, where both knots differ
            heights[1:1] = [m for m in ((low[0], high[1]), (high[0], low[1])) if m not in (low, high)]
        tries = [(h, ld) for h in heights for ld in dict.fromkeys([leads, (0.0, 0.0)])]
        plans = []  # (ok, plan, joint knots, base-frame knots); the last try is the fallback (high, vertical)
        for (lift_dz, set_dz), (lift_lead, set_lead) in tries:
            lift_w = _toward(up(g_w, lift_dz), place_w, lift_lead)
            set_w = _toward(up(place_w, set_dz), g_w, set_lead)
            knots_b = (self.to_base(lift_w), self.to_base(set_w))
            q_lift = self.ik(knots_b[0], q_grasp)
            q_set = self.ik(knots_b[1], q_lift)
            q_place = self.ik(place_b, q_set)
            q_knots = np.stack([q_grasp, q_lift, q_set, q_place])
            def clears(tr, hang=hang, reach=reach) -> bool:
                return (not known or self._drug_clears_rims(tr, hang, reach, place_xy=place_w[:2, 3])) and (
                    self._rise(tr) - g_w[2, 3] >= self.p.min_rise_m
                )

            def flat_ok(tr, hang=hang, reach=reach, clears=clears) -> bool:
                return clears(tr) and self.fingers_clear(tr, reach, pile_top_z, hang_m=hang)

            plan = self.plan(q_knots, "transfer", accept=flat_ok if known and pile_top_z is not None else None)
            ok = clears(plan[0])
            plans.append((ok, plan, q_knots, knots_b))
        _, transfer, q_transfer, (lift_b, set_b) = min(
            (c for c in plans if c[0]), key=lambda c: c[1][0].duration, default=plans[-1]
        )
        # retreat_m = 0: no retreat (a hold at the place pose; the next approach rises out of the box)
        rise = max(self.p.retreat_m, self.box_rim_z + 0.02 + 0.03 - place_w[2, 3]) if self.p.retreat_m > 0 else 0.0
        retreat_b = self.to_base(up(place_w, rise))
        wp = {
            "approach": q_approach,
            "transfer": q_transfer,
            "retreat": self._line(place_b, retreat_b, q_place) if rise > 0 else np.stack([q_place] * 4),
        }
        trajs, walls = {}, {}
        for name, q in wp.items():
            accept = None
            if name == "approach" and pile_top_z is not None:
                accept = lambda tr: self.fingers_clear(tr, APPROACH_REACH_M, pile_top_z)  # noqa: E731
            trajs[name], walls[name] = transfer if name == "transfer" else self.plan(q, name, accept=accept)
        return PickPlan(
            trajs["approach"],
            trajs["transfer"],
            trajs["retreat"],
            wp,
            {
                "start": start_b,
                "via": via_b,
                "pre": pre_b,
                "grasp": g_b,
                "lift": lift_b,
                "set_down": set_b,
                "place": place_b,
                "retreat": retreat_b,
            },
            walls,
            {k: float(t.duration) for k, t in trajs.items()},
        )

    def _drug_clears_rims(self, traj, hang: float, reach: float, n: int = 96, place_xy=None) -> bool:
        """Does the drug hanging ``hang`` below the TCP, ``reach`` around it, keep ``rim_clearance_m`` above the
        tray's and the box's rims wherever it is not wholly inside the one or the other, along ``traj``? With a
        ``packer`` holding a pile, also its ``sweep_clearance_m`` above the pile within ``reach`` (over the box and
        its rim), except in the final descent (``descent_radius_m`` of ``place_xy``)."""
        t = np.linspace(0.0, traj.duration, n)
        P = np.array([(self.T_world_base @ self.kin.forward(q))[:3, 3] for q in traj.sample(t)[0]])
        in_tray = np.all(np.abs(P[:, :2]) <= self.tray_half - reach, axis=1)
        b = (P[:, :2] - self.box_place_world[:2]) @ self.box_R  # box frame
        in_box = np.all(np.abs(b) <= self.box_half - reach, axis=1)
        over = ~(in_tray | in_box)
        top = max(self.tray_rim_z, self.box_rim_z) + self.p.rim_clearance_m
        if not np.all(P[over, 2] - hang >= top):
            return False
        return self.packer is None or place_xy is None or self.packer.sweep_clears(
            P[~in_tray], hang, reach, place_xy, float(self.box_place_world[2]))

    def _tcp_z(self, traj, t: np.ndarray) -> np.ndarray:
        """The planned TCP's world z at the times ``t``."""
        return (self.T_world_base @ self.kin.forward(traj.sample(t)[0]))[:, 2, 3]

    def _rise(self, traj, n: int = 64) -> float:
        """The highest planned TCP z (world) along ``traj``."""
        return float(self._tcp_z(traj, np.linspace(0.0, traj.duration, n)).max())

    def highest_time(self, traj, t0: float, t1: float, n: int = 64) -> float:
        """The time in [t0, t1] at which the planned TCP is highest in the world (where the loop judges the lift)."""
        t = np.linspace(t0, t1, n)
        return float(t[int(np.argmax(self._tcp_z(traj, t)))])

    def approach_waypoints(self, q_start, T_world_goal: np.ndarray) -> tuple[np.ndarray, tuple]:
        """(4, 6) joint waypoints start -> via -> pre (``approach_m`` above the goal) -> goal, and the base-frame
        poses (start, via, pre). The via point is ``approach_rise_m`` straight above the start when that is > 0
        (out of the box, like the transfer's lift-off), else the start-pre midpoint raised to ``via_height_m``.
        Raises IKError."""
        q_start = np.asarray(q_start, dtype=float)
        start_b = self.kin.forward(q_start)
        goal_b = self.to_base(T_world_goal)
        pre_b = goal_b.copy()
        pre_b[:3, 3] += self.T_base_world[:3, :3] @ np.array([0, 0, self.p.approach_m])
        if self.p.approach_rise_m > 0:
            start_w = self.T_world_base @ start_b
            via_w = _toward(start_w, T_world_goal, self.p.approach_rise_lead_m)
            via_w[2, 3] += self.p.approach_rise_m
            via_b = self.to_base(via_w)
        else:
            via_b = pre_b.copy()
            via_b[:3, 3] = 0.5 * (start_b[:3, 3] + pre_b[:3, 3])
            via_w_z = (self.T_world_base @ np.r_[via_b[:3, 3], 1.0])[2]
            via_b[:3, 3] += self.T_base_world[:3, :3] @ np.array(
                [0, 0, max(0.0, self.floor_z + self.p.via_height_m - via_w_z)]
            )
        q_via = self.ik(via_b, q_start)
        q_pre = self.ik(pre_b, q_via)
        q_goal = self.ik(goal_b, q_pre)
        return np.stack([q_start, q_via, q_pre, q_goal]), (start_b, via_b, pre_b)

    def move_to(self, q_start, T_base_goal: np.ndarray, what: str, rise_m: float = 0.08):
        """A checked 3-5-3 from ``q_start`` to a pose: straight up ``rise_m``, across, to the goal
        (recoveries, returning a wrong drug to the tray)."""
        q_start = np.asarray(q_start, dtype=float)
        s = self.kin.forward(q_start)
        lift = s.copy()
        lift[:3, 3] += self.T_base_world[:3, :3] @ np.array([0, 0, rise_m])
        above = T_base_goal.copy()
        above[:3, 3] += self.T_base_world[:3, :3] @ np.array([0, 0, rise_m])
        q1 = self.ik(lift, q_start)
        q2 = self.ik(above, q1)
        q3 = self.ik(T_base_goal, q2)
        return self.plan(np.stack([q_start, q1, q2, q3]), what)
