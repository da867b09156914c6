"""The robot interface the pick-and-place loop knows: state, execute a joint trajectory, gripper.

``inference.sim.cell.SimRobot`` (the simulated UR5 CB3 + parallel gripper in MuJoCo) is the default; a real
UR5 behind RTDE/URScript can implement the same protocol without touching the loop.

Frames: joint angles ``q`` are the UR5 DH angles of ``inference.kinematics.UR5`` (radians); ``T_base_tcp`` is
the TCP in the robot base frame (TCP z = approach direction, y = jaw closing direction); ``T_world_base``
comes from ``conf/robot/ur5.yaml``, the single source of the cell's frame convention (world origin = centre
of the tray floor's top surface, z up).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass
class RobotState:
    q: np.ndarray  # (6,) joint angles [rad]
    qd: np.ndarray  # (6,) joint velocities [rad/s]
    gripper_opening_m: float  # jaw gap [m]
    T_base_tcp: np.ndarray  # (4, 4) TCP pose in the base frame
    time_s: float = 0.0  # robot clock (simulated seconds for the sim)


@dataclass
class ExecutionResult:
    """What one motion did. ``ok`` is False on a collision, a tracking fault or an invalid command."""

    ok: bool
    reason: str = ""  # "" when ok; else e.g. "collision: wrist_3 with tray_wall_xp", "tracking error ..."
    max_tcp_error_m: float = 0.0  # max |TCP(executed) - TCP(planned)| along the motion
    # "<arm geom> with <cell geom>": the first arm contact with the tray / box / table
    collision: str | None = None
    sim_time_s: float = 0.0  # duration of the motion (simulated seconds)
    max_joint_error_rad: float = 0.0
    # a guarded move (``execute(traj, stop_error_m=...)``) that stopped where the arm met something: ok stays True
    stopped_on_contact: bool = False
    # optional curves for logging (rerun): t, q, q_ref, tcp, tcp_ref (world) at 50 Hz
    samples: dict = field(default_factory=dict)


@runtime_checkable
class Robot(Protocol):
    """A 6-joint arm with a parallel gripper."""

    T_world_base: np.ndarray  # (4, 4) base -> world

    def state(self) -> RobotState: ...

    def execute(self, traj, stop_error_m: float | None = None) -> ExecutionResult:
        """Follow ``traj`` (an ``inference.planner`` Trajectory: ``sample(t) -> (q, qd, qdd)``, ``.duration``),
        starting at the current state (its first point must be the current q). ``stop_error_m``: a guarded move
        (a place "until contact"): where the TCP lags its reference by more than this, stop and hold there with
        ``stopped_on_contact`` (a real arm: a force threshold)."""
        ...

    def move_joints(self, q_goal, duration_s: float | None = None) -> ExecutionResult:
        """A simple safe joint-space move (quintic, within the joint limits) to ``q_goal``."""
        ...

    def open_gripper(self, width_m: float | None = None) -> None:
        """Open to ``width_m`` (None = full stroke) and wait until the jaws get there."""
        ...

    def close_gripper(self) -> float:
        """Close until the force limit holds (or the jaws meet); returns the final opening [m]."""
        ...

    # optional: ``command_gripper(width_m)`` sets the jaw target without waiting (the loop falls back to
    # ``open_gripper`` where a robot lacks it)


__all__ = ["ExecutionResult", "Robot", "RobotState"]
