"""``SimRobot``: the simulated UR5 + gripper behind the ``inference.robot.Robot`` interface.

``execute(traj)`` steps MuJoCo at its 2 ms step while ``JointTracker`` follows the trajectory; every step it
checks for arm contacts with the cell (tray, dispensing box, table: a UR protective stop holds the arm where
it is and the motion is reported as failed, never raised) and the TCP error against the DH forward
kinematics of the planned q(t). Rendering never happens here.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from sim_datagen import gl  # noqa: F401

from ..cell_layout import CellLayout
from ..planner.limits import Limits
from ..robot import ExecutionResult, RobotState
from .controller import Gains, JointTracker, QuinticMove
from .gripper import GripperHandle
from .ur5 import ArmHandle

import mujoco  # noqa: E402  isort: skip

LIMITS_CONFIG = Path(__file__).resolve().parents[2] / "conf" / "planner" / "limits" / "ur5.yaml"
LOG_EVERY = 10  # samples kept for the rerun log: every 10th step (50 Hz)
ALLOW_GRACE_STEPS = 100  # a contact present at a motion's start stays allowed until 0.2 s after it parts


def load_limits(path: Path = LIMITS_CONFIG) -> tuple[Limits, float]:
    """The planner's UR5 limits (conf/planner/limits/ur5.yaml) and its TCP cap [m/s], for joint moves."""
    with open(path) as fh:
        doc = yaml.safe_load(fh)
    limits = Limits.from_config(doc)
    return limits, float((doc.get("tcp_speed") or {}).get("cap", 0.25))


class SimRobot:
    """The arm of a compiled cell model; ``model``/``data`` are shared with the ``SimCell``."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        arm: ArmHandle,
        gripper: GripperHandle,
        layout: CellLayout,
        env_geoms: list[str],
    ):
        self.model, self.data, self.arm, self.layout = model, data, arm, layout
        self.T_world_base = layout.T_world_base
        self.T_base_world = layout.T_base_world
        self.kinematics = layout.kinematics()
        ctrl = layout.controller
        self.tracker = JointTracker(
            model,
            data,
            arm.joints,
            arm.actuators,
            Gains(float(ctrl.get("natural_frequency_hz", 10.0)), float(ctrl.get("damping_ratio", 1.0))),
        )
        self.gripper = gripper.bind(model, data)
        self.stroke_m = gripper.params.stroke_m
        self.settle_steps = int(round(float(ctrl.get("settle_s", 0.15)) / model.opt.timestep))
        self.max_error_m = float(ctrl.get("max_tracking_error_m", 0.02))
        # the close is done once the jaws move slower than this (a real gripper's "object detected": the fingers
        # stalled on the force limit) or after the timeout; a drug turning between the pads creeps on below it
        self.jaw_still_m_s = float(ctrl.get("jaw_still_m_s", 1e-3))
        self.jaw_timeout_s = float(ctrl.get("jaw_timeout_s", 1.0))
        self.limits, self.tcp_cap = load_limits()
        self.tcp_site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, arm.tcp_site)
        # contact monitor: robot geoms (arm links, flange, optionally the gripper) x cell geoms
        coll = layout.collision
        robot_bodies = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in arm.link_bodies}
        robot_bodies.add(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, arm.flange_body))
        if coll.get("include_gripper", True):
            robot_bodies |= self.gripper.body_ids
        self._is_robot = np.isin(model.geom_bodyid, list(robot_bodies))
        self._is_env = np.zeros(model.ngeom, bool)
        for name in env_geoms:
            self._is_env[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)] = True
        # (geom1, geom2) -> a robot-cell pair, either order: one lookup per contact per step
        self._pair = np.outer(self._is_robot, self._is_env) | np.outer(self._is_env, self._is_robot)
        self.stop_on_collision = bool(coll.get("stop_on_collision", True))
        self.q_cmd = self.tracker.q  # the last commanded joint reference (held between motions)
        # the last motion was a window that the next one continues (no settle at its end)
        self.flowing = False

    # -- state ---------------------------------------------------------------------------------------
    @property
    def time_s(self) -> float:
        return float(self.data.time)

    def tcp_world(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self.data.site_xmat[self.tcp_site].reshape(3, 3)
        T[:3, 3] = self.data.site_xpos[self.tcp_site]
        return T

    def state(self) -> RobotState:
        mujoco.mj_kinematics(self.model, self.data)
        return RobotState(
            q=self.tracker.q,
            qd=self.tracker.qd,
            gripper_opening_m=self.gripper.opening(),
            T_base_tcp=self.T_base_world @ self.tcp_world(),
            time_s=self.time_s,
        )

    def set_joints_now(self, q) -> None:
        """Teleport the arm to ``q`` at rest (initial states only)."""
        self.data.qpos[self.tracker.qadr] = q
        self.data.qvel[self.tracker.dadr] = 0.0
        self.q_cmd = np.asarray(q, dtype=float).copy()
        self.flowing = False
        mujoco.mj_forward(self.model, self.data)

    # -- contacts ------------------------------------------------------------------------------------
    def contact_pairs(self) -> set[tuple[int, int]]:
        """(robot geom, cell geom) pairs in contact now (robot = arm links, flange, gripper; cell = tray, box,
        table)."""
        d = self.data
        if d.ncon == 0:
            return set()
        g = d.contact.geom
        hit = self._pair[g[:, 0], g[:, 1]]
        if not hit.any():
            return set()
        return {(int(a), int(b)) if self._is_robot[a] else (int(b), int(a)) for a, b in g[hit]}

    def _new_collision(self, allowed: dict) -> str | None:
        """The first contact pair not in ``allowed``: pairs already touching when a motion started (e.g. after
        a protective stop) may persist, and flicker, while the arm backs off; ``allowed`` (pair -> steps
        left) forgets a pair ``ALLOW_GRACE_STEPS`` after it parts, so touching it again later counts."""
        pairs = self.contact_pairs()
        for pair in list(allowed):
            if pair in pairs:
                allowed[pair] = ALLOW_GRACE_STEPS
            else:
                allowed[pair] -= 1
                if allowed[pair] <= 0:
                    del allowed[pair]
        new = pairs - set(allowed)
        if not new:
            return None
        a, b = min(new)
        return f"{self.model.geom(a).name} with {self.model.geom(b).name}"

    # -- motion --------------------------------------------------------------------------------------
    def execute(self, traj, stop_error_m: float | None = None) -> ExecutionResult:
        """Follow ``traj`` (``sample(t) -> q, qd, qdd`` and ``duration``), then hold its end for ``settle_s``
        (not when ``traj.settle`` is False: a window of a longer motion, which the next window continues).
        ``stop_error_m``: a guarded move: a TCP lag beyond it stops the arm and holds it there (ok, with
        ``stopped_on_contact``) before the tracking fault (``max_tracking_error_m``) could trip."""
        try:
            duration = float(traj.duration)
            q0 = traj.sample([0.0])[0][0]
        except Exception as exc:  # noqa: BLE001  (any malformed trajectory object)
            return ExecutionResult(False, f"invalid trajectory: {exc}")
        if not np.isfinite(duration) or duration < 0 or q0.shape != (6,) or not np.all(np.isfinite(q0)):
            return ExecutionResult(False, f"invalid trajectory: duration {duration}, start {q0}")
        # A window that continues a moving one starts where the previous window's REFERENCE ended: the arm lags
        # its reference in motion (the TCP tracking check bounds that lag), so its measured angles are not the
        # start. Any other motion starts from rest and must start at the arm's measured angles.
        flowing, self.flowing = self.flowing, False
        start_gap = float(np.abs(q0 - (self.q_cmd if flowing else self.tracker.q)).max())
        if start_gap > (1e-3 if flowing else 0.02):
            where = "the previous window's last reference" if flowing else "the arm's current joint angles"
            return ExecutionResult(False, f"trajectory starts {start_gap:.3f} rad away from {where}")
        dt = self.model.opt.timestep
        n_move = int(np.ceil(duration / dt))
        # a part of a motion (``inference.motion.TimeWindow``, settle = False) flows on into the next part
        settle = self.settle_steps if getattr(traj, "settle", True) else 0
        t_rel = np.arange(n_move + settle + 1) * dt
        q_ref, qd_ref, qdd_ref = traj.sample(t_rel)
        if not (np.all(np.isfinite(q_ref)) and np.all(np.isfinite(qd_ref)) and np.all(np.isfinite(qdd_ref))):
            return ExecutionResult(False, "invalid trajectory: non-finite samples")
        lo, hi = self.limits.position_min, self.limits.position_max
        if np.any(q_ref < lo - 1e-9) or np.any(q_ref > hi + 1e-9):
            return ExecutionResult(False, "invalid trajectory: outside the joint position limits")
        tcp_ref = (self.T_world_base @ self.kinematics.forward(q_ref))[:, :3, 3]
        result = self._track(q_ref, qd_ref, qdd_ref, tcp_ref, t_rel, stop_error_m)
        self.flowing = result.ok and settle == 0 and not result.stopped_on_contact
        return result

    def _track(self, q_ref, qd_ref, qdd_ref, tcp_ref, t_rel, stop_error_m=None) -> ExecutionResult:
        m, d, tr = self.model, self.data, self.tracker
        t_start = self.time_s
        max_err, max_jerr = 0.0, 0.0
        guard = float(stop_error_m) if stop_error_m else np.inf
        stopped = False
        log = {"t": [], "q": [], "q_ref": [], "tcp": [], "tcp_ref": []}
        collision, reason = None, ""
        mujoco.mj_forward(m, d)
        allowed = dict.fromkeys(self.contact_pairs(), ALLOW_GRACE_STEPS)
        n = len(t_rel)
        i = 0
        for i in range(n):
            mujoco.mj_step1(m, d)  # kinematics, M, bias and contacts of the state at t_rel[i]
            tcp = d.site_xpos[self.tcp_site]
            err = float(np.linalg.norm(tcp - tcp_ref[i]))
            max_err = max(max_err, err)
            max_jerr = max(max_jerr, float(np.abs(d.qpos[tr.qadr] - q_ref[i]).max()))
            if i % LOG_EVERY == 0:
                log["t"].append(t_start + t_rel[i])
                log["q"].append(d.qpos[tr.qadr].copy())
                log["q_ref"].append(q_ref[i].copy())
                log["tcp"].append(tcp.copy())
                log["tcp_ref"].append(tcp_ref[i].copy())
            hit = self._new_collision(allowed)
            if hit is not None and collision is None:
                collision = hit
                if self.stop_on_collision:
                    reason = f"collision: {hit}"
            if not np.isfinite(err):
                reason = "physics diverged (non-finite state)"
            elif err > self.max_error_m:
                reason = f"tracking error {err * 1000:.1f} mm > {self.max_error_m * 1000:.0f} mm"
            elif err > guard:
                stopped = True
            if reason or stopped:
                mujoco.mj_step2(m, d)  # finish this step without new torques, then stop
                break
            tr.apply(q_ref[i], qd_ref[i], qdd_ref[i])
            mujoco.mj_step2(m, d)
        if reason or stopped:
            if np.all(np.isfinite(d.qpos)):
                self.q_cmd = tr.q  # protective stop / guarded stop: hold where the arm is
                self.hold(self.settle_steps)
        else:
            self.q_cmd = q_ref[-1].copy()
        samples = {k: np.asarray(v) for k, v in log.items()}
        return ExecutionResult(
            ok=not reason,
            reason=reason,
            max_tcp_error_m=max_err,
            collision=collision,
            sim_time_s=self.time_s - t_start,
            max_joint_error_rad=max_jerr,
            samples=samples,
            stopped_on_contact=stopped and not reason,
        )

    def hold(self, n_steps: int) -> str | None:
        """Hold ``q_cmd`` for ``n_steps`` physics steps; returns the first arm collision seen, if any."""
        self.flowing = self.flowing and n_steps == 0
        zero = np.zeros(6)
        hit = None
        mujoco.mj_forward(self.model, self.data)
        allowed = dict.fromkeys(self.contact_pairs(), ALLOW_GRACE_STEPS)
        for _ in range(int(n_steps)):
            mujoco.mj_step1(self.model, self.data)
            if hit is None:
                hit = self._new_collision(allowed)
            self.tracker.apply(self.q_cmd, zero, zero)
            mujoco.mj_step2(self.model, self.data)
        return hit

    def wait(self, seconds: float) -> None:
        """Let physics run for ``seconds`` with the arm holding still."""
        self.hold(int(round(seconds / self.model.opt.timestep)))

    def move_joints(self, q_goal, duration_s: float | None = None) -> ExecutionResult:
        """A rest-to-rest quintic joint move, within the UR5 joint limits and the 250 mm/s TCP cap
        (``duration_s`` = None: the shortest such move; a given duration is stretched if it breaks them)."""
        q_goal = np.asarray(q_goal, dtype=float).reshape(-1)
        if q_goal.shape != (6,) or not np.all(np.isfinite(q_goal)):
            return ExecutionResult(
                False, f"move_joints: expected 6 finite joint angles, got {q_goal.tolist()}"
            )
        lo, hi = self.limits.position_min, self.limits.position_max
        if np.any(q_goal < lo) or np.any(q_goal > hi):
            return ExecutionResult(False, "move_joints: goal outside the joint position limits")
        move = QuinticMove.within_limits(
            self.q_cmd, q_goal, self.limits.velocity, self.limits.acceleration, self.kinematics, self.tcp_cap
        )
        if duration_s is not None and duration_s > move.duration:
            move = QuinticMove(move.q0, move.q1, float(duration_s))
        return self.execute(move)

    # -- gripper -------------------------------------------------------------------------------------
    def _settle_jaw(self, target: float | None) -> None:
        """Step (arm holding) until the jaw reaches ``target`` (or, closing, moves slower than
        ``controller.jaw_still_m_s`` for 10 checks), at most ``controller.jaw_timeout_s``."""
        dt = self.model.opt.timestep
        still, prev = 0, self.gripper.opening()
        for _ in range(int(self.jaw_timeout_s / dt / 5)):
            self.hold(5)
            w = self.gripper.opening()
            moving = abs(w - prev) / (5 * dt) > self.jaw_still_m_s
            prev = w
            still = 0 if moving else still + 1
            if target is not None and abs(w - target) < 5e-4 and still >= 4:
                return
            if target is None and still >= 10:
                return

    def open_gripper(self, width_m: float | None = None) -> None:
        w = self.stroke_m if width_m is None else float(np.clip(width_m, 0.0, self.stroke_m))
        self.gripper.command_opening(w)
        self._settle_jaw(w)

    def command_gripper(self, width_m: float | None = None) -> None:
        """Set the jaw gap target and return at once: the jaws move while the arm does (the optional
        non-blocking form of ``open_gripper`` the loop uses during the approach)."""
        self.gripper.command_opening(self.stroke_m if width_m is None else float(width_m))

    def close_gripper(self) -> float:
        self.gripper.close()
        self._settle_jaw(None)
        return self.gripper.opening()


__all__ = ["SimRobot", "load_limits"]
