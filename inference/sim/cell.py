"""``SimCell``: one MuJoCo world -- the tray, camera and drug pile of ``sim_datagen.cell.build_cell_spec``,
the UR5 (``inference.sim.ur5``) with the one gripper (``inference.sim.gripper``) on its flange, and the
dispensing box -- behind the ``Camera`` / ``Robot`` interfaces, plus the simulator's oracle.

``reset(seed)`` drops and settles a pile with ``sim_datagen``'s own code (``SceneGenerator.drop_pile``:
the data set's drop, settle and re-draw rules, no rendering), then rebuilds the cell with the arm at the
settled poses and lets it settle again with the arm holding its home posture. Package art is the data
set's (same stream). Rendering happens only in ``camera.capture()`` and ``ground_truth()``, through
``sim_datagen.render.SceneRenderer`` (one GL context); ``ground_truth`` uses ``SceneGenerator.label_instances``,
the data set's own definitions of completeness (visible / amodal pixels), on_top and grasps.

Config: ``SimCell.from_config(cfg)`` reads ``cfg.robot`` (conf/robot/ur5.yaml), ``cfg.gripper``
(conf/robot/gripper.yaml), ``cfg.sim`` (conf/sim/cell.yaml), ``cfg.cell`` (conf/sim/robot_cell.yaml) and
``cfg.datagen`` (the drop / settle / randomize / render / labels / grasps / depth_noise keys of
conf/datagen.yaml); each missing node is the repository default.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf

from datasets.errors import ConfigError
from sim_datagen import gl  # noqa: F401
from sim_datagen.art import package_texture
from sim_datagen.cell import Look, Placement, body_name, build_cell_spec, camera_pose_cv, write_texture
from sim_datagen.generate import SceneGenerator, drug_poses
from sim_datagen.labels import depth_to_mm

from ..camera import Frame
from ..cell_layout import CellLayout, load_layout
from .gripper import GripperParams, add_gripper
from .sim_robot import SimRobot
from .ur5 import add_dispensing_box, add_ur5

import mujoco  # noqa: E402  isort: skip

CONF = Path(__file__).resolve().parents[2] / "conf"
# the MuJoCo of the README's cell figures (pyproject pins it): 4.2.0 settles piles and grips differently
MEASURED_MUJOCO = "4.1.0"
DATAGEN_KEYS = ("drop", "settle", "randomize", "render", "labels", "grasps", "depth_noise", "lowres")
CELL_KEYS = {"seed", "randomize_look", "depth_noise", "settle_s", "tray_margin_m", "arm_shadows"}


def cell_config(cfg: Mapping | None = None) -> DictConfig:
    """The full cell config: repository defaults for every node ``cfg`` does not give (robot, gripper, sim,
    cell, datagen)."""
    cfg = OmegaConf.create(
        dict(cfg) if isinstance(cfg, Mapping) and not isinstance(cfg, DictConfig) else cfg or {}
    )
    datagen = OmegaConf.load(CONF / "datagen.yaml")
    out = OmegaConf.create(
        {
            "robot": OmegaConf.load(CONF / "robot" / "ur5.yaml"),
            "gripper": OmegaConf.load(CONF / "robot" / "gripper.yaml"),
            "sim": OmegaConf.load(CONF / "sim" / "cell.yaml"),
            "cell": OmegaConf.load(CONF / "sim" / "robot_cell.yaml"),
            "datagen": {k: datagen[k] for k in DATAGEN_KEYS},
        }
    )
    for key in ("robot", "gripper", "sim", "cell", "datagen"):
        if key in cfg and cfg[key] is not None:
            out[key] = OmegaConf.merge(out[key], cfg[key])
    bad = set(out.cell) - CELL_KEYS
    if bad:
        raise ConfigError(f"cell: unknown key(s) {sorted(bad)}; known: {sorted(CELL_KEYS)}")
    return out


def _generator_cfg(cfg: DictConfig) -> DictConfig:
    """The sim_datagen config the pile drop runs with (its RNG stream is (cell.seed, reset seed))."""
    g = OmegaConf.create(OmegaConf.to_container(cfg.datagen, resolve=True))
    g.sim = cfg.sim
    g.seed = int(cfg.cell.seed)
    g.min_drugs, g.max_drugs = 1, 10
    return g


class SimCamera:
    """The cell's fixed top-down D435: renders RGB + metric depth at ``capture()`` only."""

    def __init__(self, cell: SimCell):
        self.cell = cell

    def capture(self) -> Frame:
        c = self.cell
        if c.model is None:
            raise RuntimeError("SimCell: call reset(seed) before capture()")
        mujoco.mj_forward(c.model, c.data)
        r = c.renderer
        rgb = r.rgb(c.data)
        geom_map, depth = r.segment_depth(c.data)
        c._seg_cache = (c.state_key, geom_map, depth)
        if c.depth_noise:
            rng = np.random.default_rng([int(c.cfg.cell.seed), c.seed, 2, c.captures])
            mm = depth_to_mm(depth, c.cfg.datagen.depth_noise, rng)
            depth_m = mm.astype(np.float32) / 1000.0
            depth_m[mm == 0] = np.nan
        else:
            depth_m = depth.astype(np.float32).copy()
        c.captures += 1
        return Frame(
            rgb=rgb,
            depth_m=depth_m,
            K=c.params.K.copy(),
            T_world_cam=camera_pose_cv(c.model, c.data),
            stamp_s=float(c.data.time),
            meta={"capture": c.captures - 1, "seed": c.seed},
        )


class SimCell:
    """The simulated cell. ``camera`` / ``robot`` exist after the first ``reset``."""

    def __init__(self, cfg: DictConfig):
        if mujoco.__version__ != MEASURED_MUJOCO:
            warnings.warn(
                f"MuJoCo {mujoco.__version__}: the cell's figures in the README were measured with "
                f"{MEASURED_MUJOCO} (4.2.0 measured lower grasp success); pip install mujoco=={MEASURED_MUJOCO}",
                stacklevel=2,
            )
        self.cfg = cfg
        self.layout: CellLayout = load_layout(cfg.robot)
        self.gripper_params = GripperParams.from_dict(OmegaConf.to_container(cfg.gripper, resolve=True))
        tcp = np.array([0.0, 0.0, self.gripper_params.tcp_offset_m])
        if np.abs(np.asarray(self.layout.tool_offset) - tcp).max() > 1e-9:
            raise ConfigError(
                f"robot.tool_offset {list(self.layout.tool_offset)} is not the gripper's TCP {tcp.tolist()} "
                "(conf/robot/gripper.yaml: palm_size_m[2] + finger_length_m - pad_height_m / 2); make them agree"
            )
        self.generator = SceneGenerator(_generator_cfg(cfg))
        self.catalog = self.generator.catalog
        self.params = self.generator.params
        self.renderer = self.generator.renderer  # one GL context for the data set's and the cell's models
        self.depth_noise = bool(cfg.cell.depth_noise)
        self.T_world_base = self.layout.T_world_base
        self.model: mujoco.MjModel | None = None
        self.data: mujoco.MjData | None = None
        self.placements: list[Placement] = []
        self.camera = SimCamera(self)
        self.robot: SimRobot | None = None
        self.seed = -1
        self.captures = 0
        self.resets = 0
        self._seg_cache = None
        self.reset_stats: dict = {}

    @classmethod
    def from_config(cls, cfg: Mapping | None = None) -> SimCell:
        return cls(cell_config(cfg))

    # -- world -------------------------------------------------------------------------------------
    def _build(self, placements: list[Placement], look: Look) -> None:
        spec = build_cell_spec(
            placements, self.params, look, texture_slots_px=int(self.cfg.datagen.render.tex_px)
        )
        arm, flange = add_ur5(spec, self.layout)
        gripper = add_gripper(spec, parent=flange, pos=(0.0, 0.0, 0.0), params=self.gripper_params)
        box_geoms = add_dispensing_box(spec, self.layout.box)
        tray_geoms = [g.name for g in spec.geoms if g.name.startswith("tray_")]
        if not self.cfg.cell.get("arm_shadows", True):
            for g in spec.geoms:
                if g.name.startswith((arm.prefix + "_", gripper.name + "_")):
                    g.castshadow = False
        model = spec.compile()
        data = mujoco.MjData(model)
        self.model, self.data, self.placements = model, data, placements
        self.arm, self.gripper_handle = arm, gripper
        self.box_geoms, self.tray_geoms = box_geoms, tray_geoms
        self.robot = SimRobot(model, data, arm, gripper, self.layout, ["table", *tray_geoms, *box_geoms])
        self.drug_bodies = np.array(
            [
                mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body_name(k))
                for k in range(1, len(placements) + 1)
            ]
        )

    def reset(self, seed: int, n_drugs: int = 10, classes: list[str] | None = None) -> None:
        """A new pile: pile ``seed`` of the cell's stream, ``n_drugs`` drugs of random classes, or exactly
        ``classes`` (short names, one per drug; overrides ``n_drugs``). Arm at home, gripper open. A pile that
        does not settle in ``settle.max_redraws`` draws raises ``sim_datagen.generate.SceneRejected``."""
        t0 = time.perf_counter()
        ids = None
        if classes is not None:
            names = [d.short for d in self.catalog]
            bad = [c for c in classes if c not in names]
            if bad:
                raise ValueError(f"SimCell.reset: unknown class(es) {bad}; the catalog has {names}")
            ids = [names.index(c) for c in classes]
        elif not 1 <= int(n_drugs) <= 30:
            raise ValueError(f"SimCell.reset: n_drugs must be in [1, 30], got {n_drugs}")
        look = None if self.cfg.cell.randomize_look else Look()
        pile = self.generator.drop_pile(int(seed), look=look, n_drugs=int(n_drugs), classes=ids)
        poses = drug_poses(pile.model, pile.data, len(pile.placements))
        settled = [
            Placement(pl.spec, tuple(poses[k, :3]), tuple(poses[k, 3:]))
            for k, pl in enumerate(pile.placements)
        ]
        t1 = time.perf_counter()
        self._build(settled, pile.look)
        cfg = self.generator.cfg
        art_rng = np.random.default_rng([int(cfg.seed), int(seed), 1])  # the data set's art stream
        for k, pl in enumerate(settled, start=1):
            art = package_texture(
                pl.spec, art_rng, cfg.render.tex_px, cfg.randomize.hue_jitter_deg, cfg.render.print_noise
            )
            write_texture(self.model, k, art)
        self.robot.set_joints_now(self.layout.home)
        self.robot.gripper.set_opening_now(self.gripper_params.stroke_m)
        self.robot.wait(float(self.cfg.cell.settle_s))
        self.renderer.set_model(self.model)
        self.data.time = 0.0
        self.seed, self.captures, self._seg_cache = int(seed), 0, None
        self.resets += 1
        self.reset_stats = dict(
            pile.stats,
            drop_wall_s=t1 - t0,
            build_wall_s=time.perf_counter() - t1,
            wall_s=time.perf_counter() - t0,
        )

    @property
    def state_key(self) -> tuple[int, float]:
        """Changes whenever physics steps or the cell is reset (render caches key on it)."""
        return self.resets, float(self.data.time)

    @property
    def sim_time_s(self) -> float:
        return float(self.data.time) if self.data is not None else 0.0

    # -- oracle ------------------------------------------------------------------------------------
    def drug_positions(self) -> np.ndarray:
        """(n, 3) world centres of drugs 1..n."""
        return drug_poses(self.model, self.data, len(self.placements))[:, :3]

    def grasp_truth(self, T_world_tcp: np.ndarray) -> dict:
        """The simulator's view of a grasp about to close, for failure forensics (the attempt's ``truth``): the
        drug in the tray nearest the TCP (distance from the TCP to its body box), the TCP in that drug's body
        frame, the drug's half extents, and the jaws' closing axis (the TCP's y) in the body frame, all in mm /
        unit vectors. A miss with |offset| beyond a half extent across the jaws was aimed off the drug; one with
        the TCP above the drug's top was aimed too high. Empty with no drug in the tray."""
        T = np.asarray(T_world_tcp, float)
        poses = drug_poses(self.model, self.data, len(self.placements))
        best = None
        for k in self.objects_in_tray():
            R = np.zeros(9)
            mujoco.mju_quat2Mat(R, poses[k - 1, 3:])
            R = R.reshape(3, 3)
            local = R.T @ (T[:3, 3] - poses[k - 1, :3])
            half = np.asarray(self.placements[k - 1].spec.half_extents_m, float)
            outside = float(np.linalg.norm(np.maximum(np.abs(local) - half, 0.0)))
            if best is None or outside < best[0]:
                best = (outside, k, local, half, R.T @ T[:3, 1])
        if best is None:
            return {}
        outside, k, local, half, jaw = best
        return {"group": k, "class": self.placements[k - 1].spec.short,
                "tcp_in_drug_mm": np.round(1000 * local, 1).tolist(), "half_mm": np.round(1000 * half, 1).tolist(),
                "jaw_axis_in_drug": np.round(jaw, 3).tolist(), "outside_mm": round(1000 * outside, 1)}

    def held_object(self) -> int | None:
        """group_id of the drug held between both pads of jaws that squeeze, else None. Open jaws that brush a
        drug with both pads (at the release, among the drugs already in the box) hold nothing."""
        if not self.robot.gripper.squeezing():
            return None
        for k, body in enumerate(self.drug_bodies, start=1):
            if self.robot.gripper.holds(int(body)):
                return k
        return None

    def objects_in_tray(self) -> list[int]:
        """group_ids whose centre lies inside the tray walls (+ ``tray_margin_m``), below the rim + 0.1 m, not held."""
        sx, sy = self.params.tray_size_m
        m = float(self.cfg.cell.tray_margin_m)
        p = self.drug_positions()
        inside = (np.abs(p[:, 0]) <= sx / 2 + m) & (np.abs(p[:, 1]) <= sy / 2 + m) & (p[:, 2] > -0.005)
        inside &= p[:, 2] < self.params.tray_wall_height_m + 0.1
        held = self.held_object()
        return [k for k in range(1, len(p) + 1) if inside[k - 1] and k != held]

    def objects_in_box(self) -> list[int]:
        """group_ids whose centre lies inside the dispensing box, not held."""
        held = self.held_object()
        p = self.drug_positions()
        return [k for k in range(1, len(p) + 1) if k != held and self.layout.box.contains(p[k - 1])]

    def ground_truth(self) -> list[dict]:
        """Per drug in the tray: the meta.json instance (group_id, class, class_id, pose, visible_px,
        amodal_px, completeness, on_top, bbox_xyxy, grasps) plus ``mask`` (H, W bool, visible) and
        ``body_id``, for the current state, from a noise-free segmentation render."""
        if self.model is None:
            raise RuntimeError("SimCell: call reset(seed) before ground_truth()")
        mujoco.mj_forward(self.model, self.data)
        if self._seg_cache is not None and self._seg_cache[0] == self.state_key:
            _, geom_map, depth = self._seg_cache
        else:
            geom_map, depth = self.renderer.segment_depth(self.data)
            self._seg_cache = (self.state_key, geom_map, depth)
        K = self.params.K
        T = camera_pose_cv(self.model, self.data)
        instances, inst_map, _ = self.generator.label_instances(
            self.model, self.data, self.placements, geom_map, depth, K, T
        )
        in_tray = set(self.objects_in_tray())
        out = []
        for inst in instances:
            k = inst["group_id"]
            if k in in_tray:
                out.append(dict(inst, mask=inst_map == k, body_id=int(self.drug_bodies[k - 1])))
        return out

    def close(self) -> None:
        self.generator.close()


__all__ = ["SimCamera", "SimCell", "cell_config"]
