"""The cell's frame convention, read from ``conf/robot/ur5.yaml`` (the single source): where the UR5 base
stands in the world, where the dispensing box is, the tool offset (flange -> TCP), the home posture, the
pick-and-place heights, and the arm's drive/controller/collision settings.

World frame (``sim_datagen.cell``): z up, origin at the centre of the tray floor's top surface. The simulated
cell (``inference.sim``), the planner study's problems (``inference.planner.problems``) and the pipeline all
take ``T_world_base`` and the box pose from here. Pure numpy + yaml: no MuJoCo.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np
import yaml

from datasets.errors import ConfigError

from .kinematics import UR5, pose, rot_z

DEFAULT_CONFIG = Path(__file__).resolve().parents[1] / "conf" / "robot" / "ur5.yaml"
_SECTIONS = {
    "base",
    "tool_offset",
    "box",
    "home_deg",
    "approach_height_m",
    "place_height_m",
    "joints",
    "controller",
    "collision",
}
# the keys of the sections read as plain dicts (a misspelt one would silently keep its default)
_SECTION_KEYS = {
    "controller": {"natural_frequency_hz", "damping_ratio", "settle_s", "max_tracking_error_m", "jaw_still_m_s",
                   "jaw_timeout_s"},
    "joints": {"position_limit_deg", "torque_limit_nm", "armature", "damping"},
    "collision": {"include_gripper", "stop_on_collision"},
}


@dataclass(frozen=True)
class BoxSpec:
    """The dispensing box: open top, floor on the table; ``centre_world`` = centre of the inner floor's top."""

    centre_world: tuple[float, float, float] = (-0.39, 0.0, 0.0)
    yaw_deg: float = 0.0
    inner_size_m: tuple[float, float] = (0.26, 0.26)
    wall_height_m: float = 0.05
    wall_thickness_m: float = 0.008
    floor_thickness_m: float = 0.01
    rgb: tuple[float, float, float] = (0.2, 0.45, 0.75)

    @property
    def T_world_box(self) -> np.ndarray:
        return pose(self.centre_world, rot_z(np.deg2rad(self.yaw_deg)))

    def contains(self, p_world, margin_m: float = 0.0, above_rim_m: float = 0.15) -> bool:
        """Is the world point (a drug's centre) in the box: x-y within the inner walls less ``margin_m``, z
        from the floor up to ``above_rim_m`` over the rim (a drug resting on others may stick out)?"""
        p = np.linalg.inv(self.T_world_box) @ np.r_[np.asarray(p_world, dtype=float)[:3], 1.0]
        hx, hy = self.inner_size_m[0] / 2 - margin_m, self.inner_size_m[1] / 2 - margin_m
        return bool(abs(p[0]) <= hx and abs(p[1]) <= hy and -1e-3 <= p[2] <= self.wall_height_m + above_rim_m)


@dataclass(frozen=True)
class CellLayout:
    """``conf/robot/ur5.yaml`` as typed values (angles stored in radians)."""

    base_position_world: tuple[float, float, float] = (0.0, -0.45, 0.0)
    base_yaw_rad: float = np.pi / 2
    mount_plate: bool = True
    tool_offset: tuple[float, float, float] = (0.0, 0.0, 0.10)
    box: BoxSpec = field(default_factory=BoxSpec)
    home_q: tuple = tuple(np.deg2rad([230.0, -115.0, 110.0, -85.0, -90.0, 0.0]))
    approach_height_m: float = 0.15
    place_height_m: float = 0.06
    joints: dict = field(default_factory=dict)
    controller: dict = field(default_factory=dict)
    collision: dict = field(default_factory=dict)
    source: str = "<defaults>"

    # -- frames ------------------------------------------------------------------------------------
    @property
    def T_world_base(self) -> np.ndarray:
        return pose(self.base_position_world, rot_z(self.base_yaw_rad))

    @property
    def T_base_world(self) -> np.ndarray:
        return np.linalg.inv(self.T_world_base)

    def to_base(self, p_world) -> np.ndarray:
        """World point(s) (..., 3) -> base frame."""
        p = np.asarray(p_world, dtype=float)
        T = self.T_base_world
        return p @ T[:3, :3].T + T[:3, 3]

    def to_world(self, p_base) -> np.ndarray:
        p = np.asarray(p_base, dtype=float)
        T = self.T_world_base
        return p @ T[:3, :3].T + T[:3, 3]

    @property
    def tray_centre_base(self) -> np.ndarray:
        """The world origin (tray floor centre) in the base frame."""
        return self.to_base(np.zeros(3))

    @property
    def box_centre_base(self) -> np.ndarray:
        return self.to_base(np.asarray(self.box.centre_world, dtype=float))

    def kinematics(self) -> UR5:
        """The UR5 DH model with this cell's tool offset (TCP)."""
        return UR5.with_tool_offset(self.tool_offset)

    @property
    def home(self) -> np.ndarray:
        return np.asarray(self.home_q, dtype=float)

    # -- loading -----------------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, cfg: Mapping, source: str = "conf/robot/ur5.yaml") -> CellLayout:
        cfg = _plain(cfg)
        bad = sorted(set(cfg) - _SECTIONS)
        if bad:
            raise ConfigError(f"{source}: unknown key(s) {bad}; known: {sorted(_SECTIONS)}")
        base = dict(cfg.get("base") or {})
        box_cfg = dict(cfg.get("box") or {})
        box_keys = set(BoxSpec.__dataclass_fields__)
        if set(box_cfg) - box_keys:
            raise ConfigError(f"{source}: box: unknown key(s) {sorted(set(box_cfg) - box_keys)}")
        box = BoxSpec(**{k: tuple(v) if isinstance(v, list | tuple) else v for k, v in box_cfg.items()})
        home = np.asarray(cfg.get("home_deg", np.rad2deg(cls.home_q)), dtype=float)
        if home.shape != (6,) or not np.all(np.isfinite(home)):
            raise ConfigError(
                f"{source}: home_deg must be 6 finite joint angles in degrees, got {home.tolist()}"
            )
        tool = np.asarray(cfg.get("tool_offset", cls.tool_offset), dtype=float)
        if tool.shape != (3,):
            raise ConfigError(f"{source}: tool_offset must be [x, y, z] metres, got {tool.tolist()}")
        pos = np.asarray(base.get("position_world", cls.base_position_world), dtype=float)
        if pos.shape != (3,):
            raise ConfigError(f"{source}: base.position_world must be [x, y, z] metres, got {pos.tolist()}")
        if min(box.inner_size_m) <= 0 or box.wall_height_m <= 0:
            raise ConfigError(f"{source}: box.inner_size_m and box.wall_height_m must be > 0")
        for section, known in _SECTION_KEYS.items():
            unknown = sorted(set(cfg.get(section) or {}) - known)
            if unknown:
                raise ConfigError(f"{source}: {section}: unknown key(s) {unknown}; known: {sorted(known)}")
        joints = dict(cfg.get("joints") or {})
        for key in ("torque_limit_nm", "armature", "damping"):
            if key in joints and len(joints[key]) != 6:
                raise ConfigError(f"{source}: joints.{key} needs 6 values (one per joint), got {joints[key]}")
        return cls(
            base_position_world=tuple(float(v) for v in pos),
            base_yaw_rad=float(np.deg2rad(base.get("yaw_deg", 90.0))),
            mount_plate=bool(base.get("mount_plate", True)),
            tool_offset=tuple(float(v) for v in tool),
            box=box,
            home_q=tuple(float(v) for v in np.deg2rad(home)),
            approach_height_m=float(cfg.get("approach_height_m", cls.approach_height_m)),
            place_height_m=float(cfg.get("place_height_m", cls.place_height_m)),
            joints=joints,
            controller=dict(cfg.get("controller") or {}),
            collision=dict(cfg.get("collision") or {}),
            source=source,
        )


def _plain(cfg) -> dict:
    try:
        from omegaconf import DictConfig, OmegaConf

        if isinstance(cfg, DictConfig):
            return OmegaConf.to_container(cfg, resolve=True)
    except ImportError:  # pragma: no cover
        pass
    if not isinstance(cfg, Mapping):
        raise ConfigError(f"robot config: expected a mapping, got {type(cfg).__name__}")
    return dict(cfg)


def load_layout(cfg: Mapping | str | Path | None = None) -> CellLayout:
    """``conf/robot/ur5.yaml`` (default), another yaml path, or an already loaded mapping / Hydra node."""
    if cfg is None or isinstance(cfg, str | Path):
        return _load_file(str(cfg) if cfg is not None else str(DEFAULT_CONFIG))
    return CellLayout.from_dict(cfg, source="robot config")


@lru_cache(maxsize=8)
def _load_file(path: str) -> CellLayout:
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"robot config {p} not found; expected conf/robot/ur5.yaml or a copy of it")
    with open(p) as fh:
        doc = yaml.safe_load(fh) or {}
    if not isinstance(doc, dict):
        raise ConfigError(f"{p}: expected a mapping (base, tool_offset, box, home_deg, ...)")
    return CellLayout.from_dict(doc, source=str(p))


__all__ = ["BoxSpec", "CellLayout", "DEFAULT_CONFIG", "load_layout"]
