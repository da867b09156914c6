"""Joint-space tracking of a planned q(t), qd(t), qdd(t) on the simulated UR5, every physics step (500 Hz).

The law (computed torque, i.e. PD on the tracking error plus gravity/bias compensation and the inertial
feed-forward), evaluated at the state of the current step:

    tau = M(q) [qdd_ref + kp (q_ref - q) + kd (qd_ref - qd)] + qfrc_bias(q, qd) + b * qd_ref

``qfrc_bias`` is MuJoCo's gravity + Coriolis/centrifugal vector (it includes the mounted gripper and a held
object's inertia is left to the PD), ``M`` the joint-space inertia (armature included), ``b`` the joint
damping (its feed-forward). kp = omega^2, kd = 2 zeta omega give critically damped error dynamics with
natural frequency omega (conf/robot/ur5.yaml ``controller``). Torques go to the arm's motor actuators and
saturate at the UR5's joint torque limits.

Each step is ``mj_step1`` (positions, velocities, M, bias, contacts of the current state) -> this law ->
``mj_step2`` (actuation, constraints, implicitfast integration), so the compensation is never a step late.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim_datagen import gl  # noqa: F401

import mujoco  # noqa: E402  isort: skip


def _as_slice(idx: np.ndarray):
    """``idx`` as a slice when it is a contiguous ascending run, else the index array itself."""
    if len(idx) and np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx))):
        return slice(int(idx[0]), int(idx[0]) + len(idx))
    return idx


@dataclass
class Gains:
    natural_frequency_hz: float = 10.0
    damping_ratio: float = 1.0

    @property
    def kp(self) -> float:
        w = 2 * np.pi * self.natural_frequency_hz
        return w * w

    @property
    def kd(self) -> float:
        return 2 * self.damping_ratio * 2 * np.pi * self.natural_frequency_hz


class JointTracker:
    """Computed-torque tracking for the arm's joints (``qadr`` / ``dadr`` addresses, ``act`` motor ids)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, joint_names, actuator_names, gains: Gains):
        self.model, self.data = model, data
        jid = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in joint_names]
        self.qadr = np.array([model.jnt_qposadr[j] for j in jid])
        self.dadr = np.array([model.jnt_dofadr[j] for j in jid])
        self.act = np.array(
            [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in actuator_names]
        )
        self.damping = model.dof_damping[self.dadr].copy()
        self.lo = model.actuator_ctrlrange[self.act, 0].copy()
        self.hi = model.actuator_ctrlrange[self.act, 1].copy()
        self.gains = gains
        # contiguous addresses (the arm's joints come first in the cell): slices index faster than arrays
        self._q = _as_slice(self.qadr)
        self._v = _as_slice(self.dadr)
        self._u = _as_slice(self.act)
        self.kp, self.kd = gains.kp, gains.kd
        self._acc = np.zeros(model.nv)
        self._res = np.zeros(model.nv)
        self.saturated = False

    @property
    def q(self) -> np.ndarray:
        return self.data.qpos[self.qadr].copy()

    @property
    def qd(self) -> np.ndarray:
        return self.data.qvel[self.dadr].copy()

    def torque(self, q_ref, qd_ref, qdd_ref) -> np.ndarray:
        """The law at the current state (call after ``mj_step1``), before saturation."""
        d, v = self.data, self._v
        e = q_ref - d.qpos[self._q]
        ed = qd_ref - d.qvel[v]
        self._acc[v] = qdd_ref + self.kp * e + self.kd * ed
        mujoco.mj_mulM(self.model, d, self._res, self._acc)
        return self._res[v] + d.qfrc_bias[v] + self.damping * qd_ref

    def apply(self, q_ref, qd_ref, qdd_ref) -> None:
        """Set the motor torques for the current state (after ``mj_step1``), saturated at the torque limits."""
        tau = self.torque(q_ref, qd_ref, qdd_ref)
        clipped = np.clip(tau, self.lo, self.hi)
        self.saturated = bool(np.any(clipped != tau))
        self.data.ctrl[self._u] = clipped

    def step(self, q_ref, qd_ref, qdd_ref) -> None:
        """One physics step tracking (q_ref, qd_ref, qdd_ref): mj_step1, the law, mj_step2."""
        mujoco.mj_step1(self.model, self.data)
        self.apply(q_ref, qd_ref, qdd_ref)
        mujoco.mj_step2(self.model, self.data)

    def hold(self, q_ref, n_steps: int) -> None:
        zero = np.zeros(len(self.qadr))
        for _ in range(int(n_steps)):
            self.step(q_ref, zero, zero)


@dataclass(frozen=True)
class QuinticMove:
    """A rest-to-rest quintic joint move q0 -> q1 in ``duration`` s; ``sample`` like a planner Trajectory."""

    q0: np.ndarray
    q1: np.ndarray
    duration: float

    @classmethod
    def within_limits(
        cls, q0, q1, velocity, acceleration, kinematics=None, tcp_speed: float | None = None, min_s=0.05
    ) -> QuinticMove:
        """The shortest quintic within the joint velocity / acceleration limits and, with ``kinematics``
        and ``tcp_speed``, the TCP speed cap (checked on 200 samples, then scaled)."""
        q0, q1 = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
        dq = np.abs(q1 - q0)
        v = np.broadcast_to(np.asarray(velocity, dtype=float), dq.shape)
        a = np.broadcast_to(np.asarray(acceleration, dtype=float), dq.shape)
        # peak |qd| = 15/8 dq / T, peak |qdd| = 10 / sqrt(3) dq / T^2
        T = max(min_s, float(np.max(15 / 8 * dq / v)), float(np.sqrt(np.max(10 / np.sqrt(3) * dq / a))))
        move = cls(q0, q1, T)
        if kinematics is not None and tcp_speed:
            q, qd, _ = move.sample(np.linspace(0, T, 200))
            peak = float(kinematics.tcp_speed(q, qd).max())
            if peak > tcp_speed:
                move = cls(q0, q1, T * peak / tcp_speed * 1.01)
        return move

    def sample(self, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.clip(np.asarray(times, dtype=float).reshape(-1), 0.0, self.duration)
        s = t / self.duration
        p = 10 * s**3 - 15 * s**4 + 6 * s**5
        dp = (30 * s**2 - 60 * s**3 + 30 * s**4) / self.duration
        ddp = (60 * s - 180 * s**2 + 120 * s**3) / self.duration**2
        dq = self.q1 - self.q0
        return self.q0 + p[:, None] * dq, dp[:, None] * dq, ddp[:, None] * dq


__all__ = ["Gains", "JointTracker", "QuinticMove"]
