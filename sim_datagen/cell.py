"""The MuJoCo cell, built in code as an ``MjSpec``: a tray (the sorting area) on a table, a fixed top-down
camera with RealSense D435 colour intrinsics, lights, and free-floating drug packages (boxes and
cylinders with real dimensions, mass, friction and procedural textures).

``build_cell_spec`` is the reusable builder (the simulated-robot cell adds the arm to the spec it returns);
``cell_mjcf`` gives the same cell as an MJCF string (without the in-memory textures).

World frame: z up, origin at the centre of the tray floor's top surface. Contact settings follow the
measured recipe of REFERENCE.md (dt 0.002, implicitfast, elliptic cone, impratio 10, objects condim 6).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sim_datagen import gl  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)
from sim_datagen.catalog import DrugSpec

import mujoco  # noqa: E402  isort: skip

# MuJoCo camera frame (x right, y up, looking along -z) -> OpenCV camera frame (x right, y down, z forward).
MJ_TO_CV = np.diag([1.0, -1.0, -1.0])


@dataclass
class CellParams:
    """Geometry, camera and physics defaults of the cell (``cfg.sim`` in conf/sim/cell.yaml)."""

    tray_size_m: tuple[float, float] = (0.46, 0.34)  # inner floor size
    tray_wall_height_m: float = 0.04
    tray_wall_thickness_m: float = 0.01
    tray_floor_thickness_m: float = 0.01
    camera_height_m: float = 0.65
    width: int = 640
    height: int = 480
    fx: float = 615.0
    fy: float = 615.0
    cx: float = 320.0
    cy: float = 240.0
    timestep: float = 0.002
    impratio: float = 10.0
    object_condim: int = 6
    shadow_size: int = 1024

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def fovy_deg(self) -> float:
        return math.degrees(2.0 * math.atan(self.height / 2.0 / self.fy))


@dataclass
class Placement:
    """One drug instance: its class, initial pose (world, quat wxyz) and optional cube texture (6*S, S, 3)."""

    spec: DrugSpec
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    texture: np.ndarray | None = None


@dataclass
class Light:
    pos: tuple[float, float, float]
    dir: tuple[float, float, float] = (0.0, 0.0, -1.0)
    diffuse: float = 0.6
    castshadow: bool = True
    cutoff_deg: float = 35.0


@dataclass
class Look:
    """Domain-randomised appearance of one scene: tray/table colour, lights, camera pose (MuJoCo frame)."""

    tray_rgb: tuple[float, float, float] = (0.85, 0.85, 0.82)
    table_rgb: tuple[float, float, float] = (0.35, 0.33, 0.3)
    lights: list[Light] = field(
        default_factory=lambda: [Light((0.1, -0.2, 1.2)), Light((-0.3, 0.3, 1.0), diffuse=0.3)]
    )
    ambient: float = 0.3
    cam_pos: tuple[float, float, float] | None = None
    cam_quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)


def body_name(group_id: int) -> str:
    return f"drug_{group_id}"


def build_cell_spec(
    placements: list[Placement],
    params: CellParams | None = None,
    look: Look | None = None,
    texture_slots_px: int | None = None,
) -> mujoco.MjSpec:
    """The cell with ``placements`` as free bodies named ``drug_<k>`` (k = 1..n, the instance/group id).

    A placement's ``texture`` becomes cube texture ``tex_<k>``. With ``texture_slots_px``, drugs without one
    get a flat placeholder cube texture of that size, to be filled later in ``model.tex_data`` (see
    ``write_texture``), so physics can run before the package art is drawn.
    """
    p = params or CellParams()
    look = look or Look()
    spec = mujoco.MjSpec()
    spec.modelname = "pharmagrasp_cell"
    spec.option.timestep = p.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = p.impratio
    spec.visual.global_.offwidth = p.width
    spec.visual.global_.offheight = p.height
    spec.visual.quality.shadowsize = p.shadow_size
    spec.visual.headlight.ambient = [look.ambient] * 3
    spec.visual.headlight.diffuse = [0.1] * 3
    spec.visual.headlight.specular = [0.0] * 3
    spec.visual.map.znear = 0.05
    spec.visual.map.zfar = 3.0
    spec.stat.extent = 1.0  # so znear/zfar above are metres
    spec.stat.center = [0.0, 0.0, 0.1]

    world = spec.worldbody
    # matte surfaces: MuJoCo's default specular 0.5 washes a light floor out under top lighting
    spec.add_material(name="tray_mat", rgba=[*look.tray_rgb, 1.0], specular=0.05, shininess=0.1)
    spec.add_material(name="tray_wall_mat", rgba=[*(np.asarray(look.tray_rgb) * 0.9), 1.0], specular=0.05)
    spec.add_material(name="table_mat", rgba=[*look.table_rgb, 1.0], specular=0.05, shininess=0.1)
    table_z = -p.tray_floor_thickness_m
    world.add_geom(
        name="table",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[1.5, 1.5, 0.05],
        pos=[0, 0, table_z],
        material="table_mat",
    )
    sx, sy = p.tray_size_m
    t, wh, ft = p.tray_wall_thickness_m, p.tray_wall_height_m, p.tray_floor_thickness_m
    tray = world.add_body(name="tray", pos=[0, 0, 0])
    tray_geoms = [
        ("tray_floor", [sx / 2 + t, sy / 2 + t, ft / 2], [0, 0, -ft / 2]),
        ("tray_wall_xp", [t / 2, sy / 2 + t, wh / 2], [sx / 2 + t / 2, 0, wh / 2]),
        ("tray_wall_xn", [t / 2, sy / 2 + t, wh / 2], [-sx / 2 - t / 2, 0, wh / 2]),
        ("tray_wall_yp", [sx / 2, t / 2, wh / 2], [0, sy / 2 + t / 2, wh / 2]),
        ("tray_wall_yn", [sx / 2, t / 2, wh / 2], [0, -sy / 2 - t / 2, wh / 2]),
    ]
    for name, size, pos in tray_geoms:
        tray.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=size,
            pos=pos,
            material="tray_mat" if name == "tray_floor" else "tray_wall_mat",
            friction=[0.5, 0.005, 0.001],
        )

    for i, light in enumerate(look.lights):
        world.add_light(
            name=f"light_{i}",
            pos=list(light.pos),
            dir=list(light.dir),
            diffuse=[light.diffuse] * 3,
            specular=[0.1] * 3,
            castshadow=light.castshadow,
            cutoff=light.cutoff_deg,
            exponent=1.0,
        )
    cam_pos = look.cam_pos if look.cam_pos is not None else (0.0, 0.0, p.camera_height_m)
    world.add_camera(name="top", pos=list(cam_pos), quat=list(look.cam_quat), fovy=p.fovy_deg)

    for k, pl in enumerate(placements, start=1):
        body = world.add_body(name=body_name(k), pos=list(pl.pos), quat=list(pl.quat))
        body.add_freejoint(name=f"{body_name(k)}_free")
        hx, hy, hz = pl.spec.half_extents_m
        if pl.spec.shape == "box":
            gtype, size = mujoco.mjtGeom.mjGEOM_BOX, [hx, hy, hz]
        else:
            gtype, size = mujoco.mjtGeom.mjGEOM_CYLINDER, [hx, hz, 0.0]
        material = ""
        if pl.texture is not None or texture_slots_px:
            if pl.texture is not None:
                tex = spec.add_texture(
                    name=f"tex_{k}",
                    type=mujoco.mjtTexture.mjTEXTURE_CUBE,
                    width=pl.texture.shape[1],
                    height=6 * pl.texture.shape[1],
                    nchannel=3,
                )
                tex.data = pl.texture.tobytes()
            else:
                spec.add_texture(
                    name=f"tex_{k}",
                    type=mujoco.mjtTexture.mjTEXTURE_CUBE,
                    builtin=mujoco.mjtBuiltin.mjBUILTIN_FLAT,
                    width=texture_slots_px,
                    height=texture_slots_px,
                    rgb1=list(np.asarray(pl.spec.body) / 255.0),
                )
            mat = spec.add_material(name=f"mat_{k}", specular=0.2, shininess=0.3)
            mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = f"tex_{k}"
            material = f"mat_{k}"
        body.add_geom(
            name=f"{body_name(k)}_geom",
            type=gtype,
            size=size,
            mass=pl.spec.mass_kg,
            friction=list(pl.spec.friction),
            condim=p.object_condim,
            material=material,
            rgba=[1, 1, 1, 1] if material else [*(np.asarray(pl.spec.body) / 255.0), 1.0],
        )
    return spec


def cell_mjcf(placements: list[Placement], params: CellParams | None = None, look: Look | None = None) -> str:
    """MJCF text of the cell (untextured: in-memory textures are dropped, packages keep their body colour)."""
    plain = [Placement(pl.spec, pl.pos, pl.quat, None) for pl in placements]
    return build_cell_spec(plain, params, look).to_xml()


def write_texture(model: mujoco.MjModel, group_id: int, texture: np.ndarray) -> None:
    """Fill drug ``group_id``'s cube texture in a compiled model (renderers must upload it again)."""
    tex_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXTURE, f"tex_{group_id}")
    size = model.tex_width[tex_id] * model.tex_height[tex_id] * model.tex_nchannel[tex_id]
    if texture.size != size:
        raise ValueError(f"texture of drug {group_id}: {texture.shape} does not fit the model's slot")
    adr = model.tex_adr[tex_id]
    model.tex_data[adr : adr + size] = texture.reshape(-1)


def camera_pose_cv(model: mujoco.MjModel, data: mujoco.MjData, name: str = "top") -> np.ndarray:
    """4x4 camera-to-world transform with OpenCV camera axes (x right, y down, z forward)."""
    cam_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
    T = np.eye(4)
    T[:3, :3] = data.cam_xmat[cam_id].reshape(3, 3) @ MJ_TO_CV
    T[:3, 3] = data.cam_xpos[cam_id]
    return T


def scene_from_meta(
    meta: dict, catalog: dict[str, DrugSpec], where: str = "meta.json"
) -> tuple[list[Placement], Look]:
    """The placements (at their ``meta.json`` poses, group_id k at k - 1) and the camera ``Look`` of a written
    scene, to rebuild it with ``build_cell_spec``. ``catalog``: class short name -> spec. A scene whose instances
    are not numbered 1..n, or whose class is not in ``catalog``, raises ``DataError`` naming ``where``."""
    from datasets.errors import DataError

    placements = []
    for k, inst in enumerate(meta["instances"], start=1):
        if inst["group_id"] != k:
            raise DataError(f"{where}: instances must be numbered 1..n (got {inst['group_id']} at {k})")
        if inst["class"] not in catalog:
            raise DataError(f"{where}: class {inst['class']!r} is not in the catalog {sorted(catalog)}")
        pose = inst["pose"]
        placements.append(
            Placement(catalog[inst["class"]], tuple(pose["position_m"]), tuple(pose["quat_wxyz"]))
        )
    T_cam = np.asarray(meta["camera"]["T_world_cam"], float)
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, (T_cam[:3, :3] @ MJ_TO_CV).reshape(-1))
    return placements, Look(cam_pos=tuple(T_cam[:3, 3]), cam_quat=tuple(q))
