"""One scene, in memory: draw drugs and a look from the scene's own RNG, drop them into the tray, let physics
settle the pile (re-drawing scenes that do not settle or spill), render RGB / depth / segmentation / amodal
masks, and derive the labels (LabelMe polygons, meta.json with completeness and analytic grasps).

Scene ``index`` uses ``np.random.default_rng([seed, index])``: its content does not depend on shards or order.

meta.json (the contract other packages read):
  camera.K (3x3), camera.T_world_cam (4x4 camera-to-world, OpenCV axes x right, y down, z forward), depth in mm;
  tray.center_world / size_m; per instance: group_id (= LabelMe group_id, 1..n), class, class_id (catalog
  index), pose (position_m, quat_wxyz), visible_px, amodal_px (the drug rendered alone), completeness =
  visible/amodal -- the ground truth of the paper's mask-completeness grasp score (Method, target selection) --,
  on_top (no other drug covers it), bbox_xyxy (visible mask, [x0, y0, x1+1, y1+1]) and analytic grasps
  (see ``sim_datagen.grasps``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from omegaconf import DictConfig, OmegaConf

from sim_datagen import gl  # noqa: F401
from sim_datagen.art import package_texture
from sim_datagen.catalog import DrugSpec, load_catalog
from sim_datagen.cell import (
    CellParams,
    Light,
    Look,
    Placement,
    body_name,
    build_cell_spec,
    camera_pose_cv,
    write_texture,
)
from sim_datagen.grasps import GRASP_LABELS_VERSION, GraspParams, image_grasps, support_width
from sim_datagen.labels import degrade_lr, depth_to_mm, labelme_doc, polygons_from_mask
from sim_datagen.render import SceneRenderer, project
from sim_datagen.writer import write_scene

import mujoco  # noqa: E402  isort: skip

LABELME_VERSION = "5.5.0"


class SceneRejected(RuntimeError):
    """A drawn scene that did not settle in time or spilled out of the tray."""


@dataclass
class Scene:
    index: int
    scene_id: str
    seed: int
    rgb: np.ndarray  # (H, W, 3) uint8
    depth_mm: np.ndarray  # (H, W) uint16
    rgb_lr: np.ndarray  # (H/2, W/2, 3) uint8
    instance_map: np.ndarray  # (H, W) int32, 0 = background, k = group_id
    labelme: dict
    meta: dict
    amodal: list[np.ndarray] = field(
        default_factory=list
    )  # per instance (group_id k at k-1): mask rendered alone
    stats: dict = field(default_factory=dict)


@dataclass
class SettledPile:
    """A dropped and settled pile, before rendering: the pile-only cell model and its state."""

    model: mujoco.MjModel
    data: mujoco.MjData
    placements: list[Placement]
    look: Look
    stats: dict  # settle_s (simulated s), redraws


def scene_id(index: int) -> str:
    return f"scene_{index:06d}"


def _cell_params(cfg: DictConfig) -> CellParams:
    sim = OmegaConf.to_container(cfg.sim, resolve=True)
    keys = set(CellParams.__dataclass_fields__)
    kw = {k: (tuple(v) if isinstance(v, list) else v) for k, v in sim.items() if k in keys}
    return CellParams(**kw)


def _grasp_params(cfg: DictConfig) -> GraspParams:
    return GraspParams(**OmegaConf.to_container(cfg.grasps, resolve=True))


def _random_quat(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def _small_rotation_quat(rng: np.random.Generator, max_deg: float) -> np.ndarray:
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    a = math.radians(rng.uniform(0, max_deg))
    return np.array([math.cos(a / 2), *(axis * math.sin(a / 2))])


def draw_look(cfg: DictConfig, rng: np.random.Generator, p: CellParams) -> Look:
    """Domain randomisation: tray/table colour, lighting, camera pose jitter."""
    dr = cfg.randomize
    lo, hi = dr.tray_brightness
    base = rng.uniform(lo, hi)
    tray = np.clip(base + rng.normal(0, dr.tray_tint, 3), 0, 1)
    table = np.clip(rng.uniform(0.15, 0.5) + rng.normal(0, 0.05, 3), 0, 1)
    lights = []
    for i in range(int(rng.integers(dr.n_lights[0], dr.n_lights[1] + 1))):
        pos = (*rng.uniform(-dr.light_xy_m, dr.light_xy_m, 2), rng.uniform(*dr.light_z_m))
        lights.append(
            Light(
                pos=pos,
                dir=tuple(-np.asarray(pos) / np.linalg.norm(pos)),
                diffuse=float(rng.uniform(*(dr.key_diffuse if i == 0 else dr.fill_diffuse))),
                castshadow=bool(cfg.render.shadows and i == 0),
                cutoff_deg=float(dr.light_cutoff_deg),
            )
        )
    ambient = float(rng.uniform(*dr.ambient))
    # auto-exposure: scale all lights so their sum (with the 0.1 headlight) is the drawn exposure
    gain = rng.uniform(*dr.exposure) / (ambient + 0.1 + sum(light.diffuse for light in lights))
    for light in lights:
        light.diffuse *= gain
    jitter = np.asarray(rng.uniform(-1, 1, 3)) * dr.camera_pos_jitter_m
    cam_pos = (float(jitter[0]), float(jitter[1]), p.camera_height_m + float(jitter[2]))
    cam_quat = _small_rotation_quat(rng, dr.camera_rot_jitter_deg)
    return Look(
        tray_rgb=tuple(tray),
        table_rgb=tuple(table),
        lights=lights,
        ambient=ambient * gain,
        cam_pos=cam_pos,
        cam_quat=tuple(cam_quat),
    )


def draw_drops(
    cfg: DictConfig,
    rng: np.random.Generator,
    catalog: list[DrugSpec],
    p: CellParams,
    n: int,
    classes: list[int] | None = None,
):
    """``n`` drugs of random classes (or of the catalog indices ``classes``, one per drug) at random poses
    above the tray, stacked so no two bounding spheres intersect."""
    if classes is None:
        classes = rng.integers(0, len(catalog), n)
    elif len(classes) != n:
        raise ValueError(f"draw_drops: {len(classes)} classes given for {n} drugs")
    fx, fy = cfg.drop.spawn_region_frac
    sx, sy = p.tray_size_m
    centre = rng.uniform(-1, 1, 2) * np.array([sx, sy]) * cfg.drop.centre_jitter_frac
    placed: list[tuple[np.ndarray, float]] = []
    drops = []
    for c in classes:
        spec = catalog[int(c)]
        r = spec.bounding_radius_m
        xy = centre + rng.uniform(-0.5, 0.5, 2) * np.array([sx * fx, sy * fy])
        xy = np.clip(xy, [-sx / 2 + r, -sy / 2 + r], [sx / 2 - r, sy / 2 - r])
        z = r + cfg.drop.min_height_m
        for q, rq in placed:
            dxy = np.linalg.norm(q[:2] - xy)
            if dxy < r + rq + cfg.drop.gap_m:
                z = max(z, q[2] + math.sqrt((r + rq + cfg.drop.gap_m) ** 2 - dxy**2))
        pos = np.array([xy[0], xy[1], z])
        placed.append((pos, r))
        drops.append((int(c), pos, _random_quat(rng)))
    return drops


def _simulate(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    cfg: DictConfig,
    rng: np.random.Generator,
    n: int,
    launch: bool,
) -> float:
    """Drop (``launch``: with the dispensing-slot velocities) and settle; returns the settle time
    (simulated s). Raises SceneRejected."""
    st = cfg.settle
    if launch:
        # a slanted dispensing slot: everything slides in with a common horizontal velocity plus spin
        heading = rng.uniform(0, 2 * math.pi)
        slide = rng.uniform(0, cfg.drop.max_speed_mps) * np.array([math.cos(heading), math.sin(heading)])
        for k in range(n):
            adr = model.jnt_dofadr[k]
            data.qvel[adr : adr + 2] = slide + rng.normal(0, 0.05, 2)
            data.qvel[adr + 3 : adr + 6] = rng.normal(0, cfg.drop.spin_radps, 3)
    check_every = max(1, int(round(st.check_every_s / model.opt.timestep)))
    need_calm = max(1, int(round(st.hold_s / st.check_every_s)))
    max_steps = int(st.max_sim_s / model.opt.timestep)
    min_steps = int(st.min_sim_s / model.opt.timestep)
    calm = 0
    step = 0
    while step < max_steps:
        mujoco.mj_step(model, data, nstep=check_every)
        step += check_every
        qv = data.qvel.reshape(n, 6)
        if not np.isfinite(qv).all():
            raise SceneRejected("physics diverged")
        lin = np.linalg.norm(qv[:, :3], axis=1).max()
        ang = np.linalg.norm(qv[:, 3:], axis=1).max()
        calm = calm + 1 if (lin < st.lin_tol_mps and ang < st.ang_tol_radps) else 0
        if calm >= need_calm and step >= min_steps:
            return step * model.opt.timestep
    raise SceneRejected(f"not settled within {st.max_sim_s} s")


def drug_poses(model: mujoco.MjModel, data: mujoco.MjData, n: int) -> np.ndarray:
    """(n, 7) [x, y, z, qw, qx, qy, qz] of drugs 1..n, by their free joints (the model may hold more joints,
    e.g. the robot cell's arm)."""
    adr = [model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{body_name(k)}_free")]
           for k in range(1, n + 1)]  # fmt: skip
    return np.stack([data.qpos[a : a + 7] for a in adr]) if n else np.zeros((0, 7))


def _check_in_tray(data: mujoco.MjData, placements: list[Placement], p: CellParams, tol_m: float) -> None:
    """Every drug's horizontal extent must lie within the tray walls (nothing resting on or over the rim)."""
    sx, sy = p.tray_size_m
    n = len(placements)
    qpos = data.qpos.reshape(n, 7)
    out = 0
    for k, pl in enumerate(placements):
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, qpos[k, 3:])
        R = R.reshape(3, 3)
        hx = support_width(pl.spec, R, np.array([1.0, 0.0, 0.0])) / 2
        hy = support_width(pl.spec, R, np.array([0.0, 1.0, 0.0])) / 2
        x, y, z = qpos[k, :3]
        inside = abs(x) + hx <= sx / 2 + tol_m and abs(y) + hy <= sy / 2 + tol_m and 0 < z < 0.3
        out += not inside
    if out:
        raise SceneRejected(f"{out} object(s) left the tray")


def image_footprint(spec: DrugSpec, pos: np.ndarray, K: np.ndarray, T: np.ndarray, pad: int = 4):
    """Conservative image box (x0, y0, x1, y1) of a drug (its projected bounding sphere)."""
    uvz = project(pos[None], K, T)[0]
    r_px = spec.bounding_radius_m * K[0, 0] / max(uvz[2] - spec.bounding_radius_m, 1e-3) + pad
    return (int(uvz[0] - r_px), int(uvz[1] - r_px), int(uvz[0] + r_px), int(uvz[1] + r_px))


class SceneGenerator:
    """Holds the catalog and the one reusable renderer; ``generate(index)`` makes a Scene."""

    def __init__(self, cfg: DictConfig, catalog: list[DrugSpec] | None = None):
        self.cfg = cfg
        self.catalog = catalog if catalog is not None else load_catalog(cfg.sim.catalog)
        self.params = _cell_params(cfg)
        self.grasp_params = _grasp_params(cfg)
        template = [Placement(self.catalog[0], (0.0, 0.0, 0.1 * i)) for i in range(int(cfg.max_drugs))]
        template_model = build_cell_spec(template, self.params, Look(), int(cfg.render.tex_px)).compile()
        self.renderer = SceneRenderer(
            template_model, self.params.width, self.params.height, offsamples=int(cfg.render.offsamples)
        )

    def generate(self, index: int, drops=None, look: Look | None = None) -> Scene:
        """Scene ``index``. ``drops`` [(class_id, pos, quat), ...] and ``look`` override the random draw
        (deterministic test scenes); with ``drops`` given, settling is still simulated."""
        pile = self.drop_pile(index, drops, look)
        return self._render_and_label(index, pile.model, pile.data, pile.placements, pile.stats)

    def drop_pile(
        self,
        index: int,
        drops=None,
        look: Look | None = None,
        n_drugs: int | None = None,
        classes: list[int] | None = None,
    ) -> SettledPile:
        """Draw, drop and settle scene ``index``'s pile (re-drawing piles that do not settle or spill), no
        rendering. ``n_drugs`` / ``classes`` (catalog indices, one per drug) override the drawn count and
        classes (the robot cell's ``reset``); the pile's stream is otherwise the data set's."""
        cfg = self.cfg
        rng = np.random.default_rng([int(cfg.seed), int(index)])
        p = self.params
        n_drawn = int(rng.integers(cfg.min_drugs, cfg.max_drugs + 1))  # fixed across re-draws: stays uniform
        n = n_drawn if n_drugs is None else int(n_drugs)
        if classes is not None:
            n = len(classes)
        for attempt in range(int(cfg.settle.max_redraws) + 1):
            scene_look = look if look is not None else draw_look(cfg, rng, p)
            scene_drops = drops if drops is not None else draw_drops(cfg, rng, self.catalog, p, n, classes)
            placements = [Placement(self.catalog[c], tuple(pos), tuple(quat)) for c, pos, quat in scene_drops]
            model = build_cell_spec(
                placements, p, scene_look, texture_slots_px=int(cfg.render.tex_px)
            ).compile()
            data = mujoco.MjData(model)
            try:
                settle_s = _simulate(model, data, cfg, rng, len(placements), launch=drops is None)
                _check_in_tray(data, placements, p, float(cfg.settle.tray_tolerance_m))
            except SceneRejected:
                if drops is not None or attempt == int(cfg.settle.max_redraws):
                    raise
                continue
            return SettledPile(model, data, placements, scene_look, dict(settle_s=settle_s, redraws=attempt))
        raise AssertionError("unreachable")

    def _render_and_label(self, index: int, model, data, placements, stats: dict) -> Scene:
        cfg, p = self.cfg, self.params
        rng = np.random.default_rng([int(cfg.seed), int(index), 1])  # post-physics stream: art and noise
        for k, pl in enumerate(placements, start=1):
            art = package_texture(
                pl.spec, rng, cfg.render.tex_px, cfg.randomize.hue_jitter_deg, cfg.render.print_noise
            )
            write_texture(model, k, art)
        mujoco.mj_forward(model, data)
        r = self.renderer
        r.set_model(model)
        rgb = r.rgb(data)
        geom_map, depth = r.segment_depth(data)
        K = p.K
        T = camera_pose_cv(model, data)
        instances, inst_map, amodal = self.label_instances(model, data, placements, geom_map, depth, K, T)
        shapes = []
        for k, pl in enumerate(placements, start=1):
            for poly in polygons_from_mask(inst_map == k, cfg.labels.min_part_px, cfg.labels.simplify_px):
                shapes.append(
                    {
                        "label": pl.spec.short,
                        "points": poly,
                        "group_id": k,
                        "description": "",
                        "shape_type": "polygon",
                        "flags": {},
                        "mask": None,
                    }
                )
        sid = scene_id(index)
        meta = {
            "scene_id": sid,
            "seed": int(cfg.seed),
            "width": p.width,
            "height": p.height,
            "camera": {"K": K.tolist(), "T_world_cam": T.tolist(), "depth_unit": "mm"},
            "tray": {"center_world": [0.0, 0.0, 0.0], "size_m": [float(v) for v in p.tray_size_m]},
            "grasp_labels": GRASP_LABELS_VERSION,
            "instances": instances,
        }
        depth_mm = depth_to_mm(depth, cfg.depth_noise, rng)
        rgb_lr = degrade_lr(rgb, cfg.lowres, rng)
        return Scene(
            index=index,
            scene_id=sid,
            seed=int(cfg.seed),
            rgb=rgb,
            depth_mm=depth_mm,
            rgb_lr=rgb_lr,
            instance_map=inst_map,
            labelme=labelme_doc(shapes, p.width, p.height, LABELME_VERSION),
            meta=meta,
            amodal=amodal,
            stats=stats,
        )

    def label_instances(self, model, data, placements, geom_map, depth, K, T):
        """The meta.json ``instances`` of a rendered state (``self.renderer`` set to ``model``; ``geom_map`` and
        ``depth`` from its ``segment_depth``): visible / amodal pixels, completeness = visible / amodal,
        on_top, bbox and analytic grasps per drug; also the (H, W) instance map (k = group_id) and the amodal
        masks (group_id k at k - 1). The robot cell's oracle uses this too: one definition of the labels."""
        cfg = self.cfg
        r = self.renderer
        n = len(placements)
        geom_ids = [
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{body_name(k)}_geom")
            for k in range(1, n + 1)
        ]
        inst_map = np.zeros(geom_map.shape, np.int32)
        for k, g in enumerate(geom_ids, start=1):
            inst_map[geom_map == g] = k
        poses = drug_poses(model, data, n)
        feet = [image_footprint(pl.spec, poses[k, :3], K, T) for k, pl in enumerate(placements)]
        amodal = r.amodal_masks(data, geom_ids, feet)

        instances = []
        for k, pl in enumerate(placements, start=1):
            vis = inst_map == k
            vis_px, amo_px = int(vis.sum()), int(amodal[k - 1].sum())
            pos, quat = poses[k - 1, :3].copy(), poses[k - 1, 3:].copy()
            R = np.empty(9)
            mujoco.mju_quat2Mat(R, quat)
            R = R.reshape(3, 3)
            # pixels of this drug hidden by another drug (the tray wall hiding it is not "covered")
            covered_by = amodal[k - 1] & (inst_map > 0) & ~vis
            covered = int(covered_by.sum())
            grasps = (
                image_grasps(pl.spec, pos, R, self.grasp_params, K, T, vis, covered_by, depth)
                if vis_px
                else []
            )
            ys, xs = np.nonzero(vis)
            bbox = (
                [int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1]
                if vis_px
                else [0, 0, 0, 0]
            )
            instances.append(
                {
                    "group_id": k,
                    "class": pl.spec.short,
                    "class_id": self.catalog.index(pl.spec),
                    "pose": {"position_m": [float(v) for v in pos], "quat_wxyz": [float(v) for v in quat]},
                    "visible_px": vis_px,
                    "amodal_px": amo_px,
                    "completeness": float(vis_px / amo_px) if amo_px else 0.0,
                    "on_top": bool(vis_px > 0 and covered <= cfg.labels.on_top_tolerance_px),
                    "bbox_xyxy": bbox,
                    "grasps": grasps,
                }
            )
        return instances, inst_map, amodal

    def close(self) -> None:
        self.renderer.close()


_GENERATORS: dict[int, SceneGenerator] = {}


def generate_scene(cfg: DictConfig, index: int) -> Scene:
    """Scene ``index`` of the data set described by ``cfg`` (a cached generator per config object)."""
    gen = _GENERATORS.get(id(cfg))
    if gen is None or gen.cfg is not cfg:
        gen = _GENERATORS[id(cfg)] = SceneGenerator(cfg)
    return gen.generate(index)


__all__ = ["Scene", "SceneGenerator", "SceneRejected", "generate_scene", "scene_id", "write_scene"]
