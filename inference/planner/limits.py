"""Kinematic limits of the arm: joint position, velocity and acceleration, and an optional TCP speed cap.

UR5 (CB3) defaults: ±360° on every joint, 180°/s on every joint, and π rad/s² (UR publishes no
acceleration limit; π rad/s² is the MoveIt value, see REFERENCE.md). The TCP cap (the lab-safe
250 mm/s) is off unless asked for: it is checked through forward kinematics along the path.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from datasets.errors import ConfigError

UR5_VELOCITY = np.pi  # rad/s, 180°/s
UR5_ACCELERATION = np.pi  # rad/s²
UR5_POSITION = 2 * np.pi  # rad, ±360°


def _per_joint(value, n_joints: int, key: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size == 1:
        arr = np.full(n_joints, float(arr[0]))
    if arr.size != n_joints:
        raise ConfigError(f"limits.{key}: expected 1 or {n_joints} values, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"limits.{key}: values must be finite, got {arr.tolist()}")
    return arr


@dataclass(frozen=True)
class Limits:
    """Per-joint limits (rad, rad/s, rad/s²) and an optional TCP speed cap (m/s, None = off)."""

    velocity: np.ndarray  # (J,)
    acceleration: np.ndarray  # (J,)
    position_min: np.ndarray  # (J,)
    position_max: np.ndarray  # (J,)
    tcp_speed: float | None = None

    def __post_init__(self):
        j = self.n_joints
        for key in ("velocity", "acceleration", "position_min", "position_max"):
            arr = getattr(self, key)
            if arr.shape != (j,) or not np.all(np.isfinite(arr)):
                raise ConfigError(f"limits.{key}: expected {j} finite values, got {np.asarray(arr).tolist()}")
        for key in ("velocity", "acceleration"):
            arr = getattr(self, key)
            if np.any(arr <= 0):
                bad = [i for i in range(j) if arr[i] <= 0]
                raise ConfigError(
                    f"limits.{key}: must be > 0 on every joint, joints {bad} are {arr[bad].tolist()}"
                )
        if np.any(self.position_min >= self.position_max):
            raise ConfigError("limits.position_min must be below limits.position_max on every joint")
        if self.tcp_speed is not None and not (np.isfinite(self.tcp_speed) and self.tcp_speed > 0):
            raise ConfigError(
                f"limits.tcp_speed.cap: an unreachable TCP cap {self.tcp_speed} m/s; it must be > 0"
            )

    @property
    def n_joints(self) -> int:
        return int(np.asarray(self.velocity).shape[0])

    @classmethod
    def ur5(cls, acceleration: float = UR5_ACCELERATION, tcp_speed: float | None = None) -> Limits:
        return cls.build(6, UR5_VELOCITY, acceleration, -UR5_POSITION, UR5_POSITION, tcp_speed)

    @classmethod
    def build(cls, n_joints, velocity, acceleration, position_min, position_max, tcp_speed=None) -> Limits:
        return cls(
            velocity=_per_joint(velocity, n_joints, "velocity"),
            acceleration=_per_joint(acceleration, n_joints, "acceleration"),
            position_min=_per_joint(position_min, n_joints, "position_min"),
            position_max=_per_joint(position_max, n_joints, "position_max"),
            tcp_speed=None if tcp_speed is None else float(tcp_speed),
        )

    @classmethod
    def from_config(cls, cfg: Mapping) -> Limits:
        """``cfg`` is the ``limits`` section: n_joints, velocity, acceleration, position_min/max, tcp_speed."""
        for key in ("n_joints", "velocity", "acceleration", "position_min", "position_max"):
            if key not in cfg:
                raise ConfigError(f"limits.{key} is missing (see conf/planner/limits/ur5.yaml)")
        tcp = cfg.get("tcp_speed") or {}
        cap = float(tcp["cap"]) if tcp.get("enabled", False) else None
        return cls.build(
            int(cfg["n_joints"]),
            cfg["velocity"],
            cfg["acceleration"],
            cfg["position_min"],
            cfg["position_max"],
            cap,
        )

    def check_waypoints(self, waypoints) -> np.ndarray:
        """Return the (4, J) float array, or raise ValueError naming the problem."""
        q = np.asarray(waypoints, dtype=float)
        if q.ndim != 2 or q.shape[0] != 4:
            raise ValueError(
                f"waypoints: expected shape (4, n_joints) = start, lift-off, set-down, goal; got {q.shape}"
            )
        if q.shape[1] != self.n_joints:
            raise ValueError(
                f"waypoints: wrong joint count {q.shape[1]}, the limits are for {self.n_joints} joints"
            )
        if not np.all(np.isfinite(q)):
            rows, cols = np.nonzero(~np.isfinite(q))
            raise ValueError(
                f"waypoints: NaN/inf at (waypoint, joint) {list(zip(rows.tolist(), cols.tolist()))}"
            )
        low, high = q < self.position_min, q > self.position_max
        if np.any(low | high):
            w, j = np.argwhere(low | high)[0]
            raise ValueError(
                f"waypoints: waypoint {w} joint {j} = {q[w, j]:.4f} rad is outside the joint limits "
                f"[{self.position_min[j]:.4f}, {self.position_max[j]:.4f}]"
            )
        return q
