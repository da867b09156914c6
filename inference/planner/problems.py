"""Pick-and-place problems for the planner study: the paper-like fixed problem and random UR5 cell moves.

Cell layout (robot base frame, metres; the table top is z = 0):
  - the drug tray is in front of the robot, centre (0.45, 0.0, 0.0), picks uniform over 0.20 × 0.16 m;
  - the dispensing box is to the robot's left, centre (0.0, 0.45, 0.0), places uniform over 0.10 × 0.10 m;
  - the gripper points straight down, yaw uniform in [−90°, 90°] (a parallel jaw is symmetric);
  - grasp at 0.03 m above the tray floor, release at 0.08 m above the box floor (drop-in), lift-off and
    set-down 0.15 m above those; the TCP is ``tool_offset`` (default 0.15 m) beyond the flange.
Joint waypoints come from the analytic IK, each the solution nearest the previous one (the first
nearest the home posture (180°, −90°, 90°, −90°, −90°, 0), arm towards +x, tool down), so the four points
keep one arm configuration. A parallel jaw is symmetric under a half turn, so each pose also offers
its yaw + 180° solutions, which keeps the wrist from unwinding.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kinematics import UR5, IKError, choose_nearest, pose, rot_z, top_down
from .limits import Limits

HOME = np.array([np.pi, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0])  # tool down, arm towards +x


def fixed_problem() -> tuple[np.ndarray, Limits]:
    """REFERENCE.md's test problem (degrees in the source): T* = 2.9194 s, |v| <= 3.14, |a| <= 4."""
    deg = np.array(
        [
            [-30, -100, 100, -90, -90, 0],
            [-25, -88, 85, -82, -88, 5],
            [60, -80, 78, -95, -92, 95],
            [65, -95, 98, -90, -90, 100],
        ],
        dtype=float,
    )
    return np.deg2rad(deg), Limits.build(6, 3.14, 4.0, -2 * np.pi, 2 * np.pi)


@dataclass(frozen=True)
class Cell:
    tray_centre: tuple = (0.45, 0.0, 0.0)
    tray_size: tuple = (0.20, 0.16)
    box_centre: tuple = (0.0, 0.45, 0.0)
    box_size: tuple = (0.10, 0.10)
    grasp_height: float = 0.03
    place_height: float = 0.08
    approach_height: float = 0.15


def cell_poses(cell: Cell, rng: np.random.Generator) -> list[np.ndarray]:
    """Four TCP poses: grasp, lift-off above it, set-down above the box, release."""
    tc, bc = np.asarray(cell.tray_centre), np.asarray(cell.box_centre)
    pick = tc + np.r_[rng.uniform(-0.5, 0.5, 2) * cell.tray_size, cell.grasp_height]
    place = bc + np.r_[rng.uniform(-0.5, 0.5, 2) * cell.box_size, cell.place_height]
    up = np.array([0.0, 0.0, cell.approach_height])
    yaw_pick, yaw_place = rng.uniform(-np.pi / 2, np.pi / 2, 2)
    return [
        pose(pick, top_down(yaw_pick)),
        pose(pick + up, top_down(yaw_pick)),
        pose(place + up, top_down(yaw_place)),
        pose(place, top_down(yaw_place)),
    ]


def random_problems(
    n: int, seed: int, kinematics: UR5, limits: Limits, cell: Cell = Cell(), max_tries: int = 10
) -> tuple[list[np.ndarray], int]:
    """``n`` random (4, 6) joint waypoint sets and the number of draws rejected (IK out of reach)."""
    rng = np.random.default_rng(seed)
    problems, rejected = [], 0
    while len(problems) < n:
        if rejected > max_tries * max(n, 1):
            raise IKError(f"problem set: {rejected} draws out of reach; check the cell layout")
        poses = cell_poses(cell, rng)
        try:
            q, ref = [], HOME
            flip = np.eye(4)
            flip[:3, :3] = rot_z(np.pi)
            for T in poses:
                solutions = np.concatenate([kinematics.inverse(T), kinematics.inverse(T @ flip)])
                ref = choose_nearest(solutions, ref, limits.position_min, limits.position_max)
                q.append(ref)
        except IKError:
            rejected += 1
            continue
        problems.append(np.asarray(q))
    return problems, rejected
