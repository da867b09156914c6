"""Pick-and-place problems for the planner study: the paper-like fixed problem and random UR5 cell moves.

Cell layout (robot base frame, metres), from ``conf/robot/ur5.yaml`` (``inference.cell_layout``, the one
frame convention the simulated cell and the pipeline read too):
  - the drug tray is in front of the robot: its floor centre (the world origin) is at (0.45, 0.0, 0.0) in the
    base frame; picks uniform over 0.20 × 0.16 m around it;
  - the dispensing box is right beside the tray, floor centre (0.45, 0.39, 0.0) (until issue 10's re-layout:
    (0.0, 0.45, 0.0), to the robot's left); places uniform over 0.10 × 0.10 m;
  - the gripper points straight down, yaw uniform in [−90°, 90°] (a parallel jaw is symmetric);
  - grasp at 0.03 m above the tray floor, release ``place_height_m`` (0.06 m) above the box floor (drop-in),
    lift-off and set-down ``approach_height_m`` (0.15 m) above those; the TCP is the planner config's
    ``kinematics.tool_offset`` beyond the flange.
Joint waypoints come from the analytic IK, each the solution nearest the previous one (the first nearest the
cell's home posture ``home_deg``, tool down between tray and box; it selects the same elbow-up branch as the
old reference (180°, −90°, 90°, −90°, −90°, 0), so the problem set is unchanged), so the four points keep
one arm configuration. A parallel jaw is symmetric under a half turn, so each pose also offers
its yaw + 180° solutions, which keeps the wrist from unwinding.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..cell_layout import load_layout
from ..kinematics import UR5, IKError, choose_nearest, pose, rot_z, top_down
from .limits import Limits


def _layout(attr: str):
    """A Cell default read from conf/robot/ur5.yaml (rounded to 1e-12 m: exact zeros stay zeros)."""

    def read():
        layout = load_layout()
        value = getattr(layout, attr)
        return tuple(float(v) for v in np.round(value, 12)) if np.ndim(value) else float(value)

    return field(default_factory=read)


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
    """Pick and place regions in the base frame; centres and heights default to conf/robot/ur5.yaml."""

    tray_centre: tuple = _layout("tray_centre_base")
    tray_size: tuple = (0.20, 0.16)
    box_centre: tuple = _layout("box_centre_base")
    box_size: tuple = (0.10, 0.10)
    grasp_height: float = 0.03
    place_height: float = _layout("place_height_m")
    approach_height: float = _layout("approach_height_m")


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
    n: int, seed: int, kinematics: UR5, limits: Limits, cell: Cell | None = None, max_tries: int = 10
) -> tuple[list[np.ndarray], int]:
    """``n`` random (4, 6) joint waypoint sets and the number of draws rejected (IK out of reach)."""
    cell = Cell() if cell is None else cell
    home = load_layout().home
    rng = np.random.default_rng(seed)
    problems, rejected = [], 0
    while len(problems) < n:
        if rejected > max_tries * max(n, 1):
            raise IKError(f"problem set: {rejected} draws out of reach; check the cell layout")
        poses = cell_poses(cell, rng)
        try:
            q, ref = [], home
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
