"""The ONE two-finger parallel-jaw gripper (85 mm stroke, force-limited), added to an ``mujoco.MjSpec``.

The physical grasp trials (issue 9) use it free-floating; the UR5 cell (issue 10) mounts the same model on
the flange. Contact and actuation follow REFERENCE.md, "MuJoCo contact settings for reliable parallel-jaw
grasps" (the global options -- dt 0.002, implicitfast, elliptic cone, impratio 10 -- are set by
``sim_datagen.cell.build_cell_spec``):

- box finger pads, ``priority 1`` (the pad's settings govern the contact), ``condim 4``, friction
  ``1 0.005 0.0001``, ``solref 0.004 1``, ``solimp 0.95 0.99 0.001 0.5 2``;
- two slide joints mirrored by a joint equality; one position actuator on a fixed tendon summing both
  joints (tendon length = jaw gap), kp 1000, kv 20, forcerange +-40 N;
- ``GripperIO.close()`` commands a gap far past contact, so the force limit (40 N) sets the grip.

Geometry (``GripperParams``): a 30 x 50 x 30 mm body; per finger a 20 mm wide, 10 mm thick (3 mm pad +
7 mm link), 80 mm long finger and a rack at body height that reaches ``stroke / 2`` inward, so at the body
the gripper is never wider than its open fingers (a rigid 110 mm body hit tall neighbours of small
targets in 8 of 963 oracle trials). Pad 20 x 20 mm at the finger tip; joint limits 0..stroke/2 per finger
with stiff limit solref (the default lets the 40 N close push the fingers past each other).

Frames (all right-handed):

- gripper base frame ``<name>_base``: origin at the centre of the mounting face (top of the palm),
  z = approach direction (palm -> finger tips), y = jaw closing/opening direction, x = along the pads;
- TCP site ``<name>_tcp``: between the pads, at the centre of the pad area, ``tcp_offset_m`` (0.10 m by
  default) along the base z axis; same axes as the base (z along the approach, pointing down for a
  top-down grasp; y = jaw closing direction). The finger tips are ``pad_height_m / 2`` (10 mm) beyond it.

Free-floating (``parent=None``): the base hangs from a body ``<name>_mount`` with 6 position-actuated joints
(slides x, y, z along the world axes, then hinges yaw z, pitch y, roll x), gravity-compensated. Stiff joint
servos (implicit damping under implicitfast) give clean, repeatable motion with no weld compliance; the
mount's contact forces stay physical. Move it with ``GripperIO.set_tcp_target`` (servo targets) or
``GripperIO.place`` (teleport, e.g. at the start of a trial).

Mounting on the UR5 (helper B1, ``inference/sim/ur5.py``)::

    handle = add_gripper(spec, parent=flange_body)      # pos=(0,0,0), quat=(1,0,0,0): base frame = flange
    # the base z axis must be the flange z axis (out of the tool plate); then the TCP is
    # params.tcp_offset_m (0.10 m) along flange z: put  tool_offset: [0, 0, 0.10]  in conf/robot/ur5.yaml
    # (or read GripperParams.tcp_offset_m), and the TCP y axis is the jaw closing direction.

The mounted gripper has no gravity compensation and no base actuators: the arm's controller carries it
(body 0.40 kg + 2 x 0.065 kg fingers, centre of mass ~ 0.03 m along flange z). Bind it with
``handle.bind(model, data)`` -> ``GripperIO`` (``command_opening``, ``close``, ``opening``, ``holds``,
``tcp_pose``); ``GripperParams.jaw_geometry()`` is what ``inference.grasp_pose.grasp_to_world`` needs.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
import yaml

from datasets.errors import ConfigError
from inference.grasp_pose import R_TOP_DOWN, JawGeometry
from sim_datagen import gl  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)

import mujoco  # noqa: E402  isort: skip

DEFAULT_CONFIG = Path(__file__).resolve().parents[2] / "conf" / "robot" / "gripper.yaml"

# R_TOP_DOWN (inference.grasp_pose): base orientation of the free gripper in its mount at zero joint angles:
# approach (z) = world -z, jaw closing direction (y) = world +x, so yaw = the world angle of the jaw line.
FREE_AXES = ("x", "y", "z", "yaw", "pitch", "roll")


@dataclass
class GripperParams:
    """Geometry, contact and actuation of the gripper (``conf/robot/gripper.yaml``; REFERENCE.md defaults)."""

    stroke_m: float = 0.085  # max jaw gap (pad face to pad face)
    force_n: float = 40.0  # grip force limit: actuator forcerange +-force_n on the tendon
    kp: float = 1000.0  # jaw position servo [N/m of gap]
    kv: float = 20.0
    close_overdrive_m: float = 0.06  # close() commands a gap of -this: kp * overdrive > force_n saturates
    pad_width_m: float = 0.02  # pad extent along x (= sim_datagen GraspParams.jaw_size_m)
    pad_height_m: float = 0.02  # pad extent along the approach
    pad_thickness_m: float = 0.003
    finger_thickness_m: float = 0.01  # pad + finger link along the closing direction (= labels' value)
    finger_length_m: float = 0.08  # palm underside -> finger tip
    palm_size_m: tuple[float, float, float] = (0.03, 0.05, 0.03)  # x, y, z (z: mounting face -> underside)
    palm_mass_kg: float = 0.4
    finger_mass_kg: float = 0.05
    pad_friction: tuple[float, float, float] = (1.0, 0.005, 0.0001)
    pad_condim: int = 4
    pad_priority: int = 1
    pad_solref: tuple[float, float] = (0.004, 1.0)
    pad_solimp: tuple[float, float, float, float, float] = (0.95, 0.99, 0.001, 0.5, 2.0)
    finger_damping: float = 1.0
    # free-floating base servos (parent=None only)
    free_kp_lin: float = 20000.0  # [N/m]
    free_kv_lin: float = 300.0
    free_kp_rot: float = 200.0  # [N m/rad]
    free_kv_rot: float = 4.0
    free_armature: float = 0.01

    @property
    def tcp_offset_m(self) -> float:
        """Base (mounting face) -> TCP (pad centre) along the approach axis."""
        return self.palm_size_m[2] + self.finger_length_m - self.pad_height_m / 2

    def jaw_geometry(self, **kw) -> JawGeometry:
        """The pad geometry ``inference.grasp_pose.grasp_to_world`` places the jaws with (``kw``: its other
        fields, e.g. ``max_insertion_m``)."""
        return JawGeometry(
            pad_height_m=self.pad_height_m,
            finger_thickness_m=self.finger_thickness_m,
            pad_width_m=self.pad_width_m,
            **kw,
        )

    @classmethod
    def from_dict(cls, cfg: dict | None, where: str = "gripper") -> GripperParams:
        """Params from a mapping (a YAML/Hydra node); unknown keys are a ConfigError naming the key."""
        cfg = dict(cfg or {})
        known = {f.name for f in fields(cls)}
        bad = sorted(set(cfg) - known)
        if bad:
            raise ConfigError(f"{where}: unknown key(s) {bad}; known keys: {sorted(known)}")
        kw = {k: tuple(v) if isinstance(v, list | tuple) else v for k, v in cfg.items()}
        p = cls(**kw)
        if not 0.0 < p.stroke_m <= 0.2:
            raise ConfigError(f"{where}.stroke_m: {p.stroke_m} must be in (0, 0.2] m")
        if p.force_n <= 0 or p.kp * p.close_overdrive_m <= p.force_n:
            raise ConfigError(
                f"{where}: kp * close_overdrive_m ({p.kp * p.close_overdrive_m:g} N) must exceed force_n "
                f"({p.force_n} N) so that close() is force-limited"
            )
        if p.pad_solref[0] < 0.004 - 1e-12:
            raise ConfigError(f"{where}.pad_solref: time constant {p.pad_solref[0]} < 2 x timestep (0.004)")
        return p

    def to_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


def load_gripper_params(path: str | Path | None = None) -> GripperParams:
    """Read ``conf/robot/gripper.yaml`` (or ``path``) into GripperParams."""
    path = Path(path) if path is not None else DEFAULT_CONFIG
    if not path.is_file():
        raise ConfigError(
            f"gripper config {path} not found; point it at a gripper.yaml (conf/robot/gripper.yaml)"
        )
    with open(path) as fh:
        doc = yaml.safe_load(fh) or {}
    if not isinstance(doc, dict):
        raise ConfigError(f"{path}: expected a mapping of GripperParams keys")
    return GripperParams.from_dict(doc, where=str(path))


@dataclass
class GripperHandle:
    """Names of the gripper's elements inside the compiled model."""

    name: str
    params: GripperParams
    tcp_site: str
    actuator: str
    finger_joints: tuple[str, str]
    pad_geoms: tuple[str, str]
    base_body: str
    finger_bodies: tuple[str, str]
    free: bool  # True: free-floating (mount joints + actuators below)
    mount_body: str | None = None
    mount_joints: tuple[str, ...] = ()
    mount_actuators: tuple[str, ...] = ()
    base_quat_in_mount: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> GripperIO:
        return GripperIO(self, model, data)


def _quat_from_mat(R: np.ndarray) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=np.float64).reshape(-1))
    return q


def _mat_from_quat(q) -> np.ndarray:
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, np.asarray(q, dtype=np.float64))
    return R.reshape(3, 3)


def add_gripper(
    spec: mujoco.MjSpec,
    parent: mujoco.MjsBody | None = None,
    *,
    name: str = "gripper",
    params: GripperParams | None = None,
    pos=(0.0, 0.0, 0.3),
    quat=None,
) -> GripperHandle:
    """Add the gripper to ``spec``.

    ``parent=None``: free-floating; ``pos``/``quat`` are the base's initial world pose (``quat=None``: top
    down, jaw closing along world x). ``parent=<body>``: mounted rigidly at ``pos``/``quat`` in the parent
    frame (``quat=None``: identity, e.g. the UR5 flange with ``pos=(0, 0, 0)``).
    """
    p = params or GripperParams()
    free = parent is None
    mount_body, mount_joints, mount_acts = None, (), ()
    if free:
        R0 = _mat_from_quat(quat) if quat is not None else R_TOP_DOWN
        mount = spec.worldbody.add_body(name=f"{name}_mount", pos=list(pos))
        mount.gravcomp = 1.0
        mount_body = mount.name
        axes = [(1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 0, 1), (0, 1, 0), (1, 0, 0)]
        jnames = []
        for ax_name, axis in zip(FREE_AXES, axes, strict=True):
            j = mount.add_joint(
                name=f"{name}_{ax_name}",
                type=mujoco.mjtJoint.mjJNT_SLIDE if ax_name in "xyz" else mujoco.mjtJoint.mjJNT_HINGE,
                axis=list(axis),
                armature=p.free_armature,
            )
            jnames.append(j.name)
        mount_joints = tuple(jnames)
        anames = []
        for jn, ax_name in zip(jnames, FREE_AXES, strict=True):
            lin = ax_name in "xyz"
            a = spec.add_actuator(name=f"{jn}_servo", target=jn, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            a.set_to_position(
                kp=p.free_kp_lin if lin else p.free_kp_rot, kv=p.free_kv_lin if lin else p.free_kv_rot
            )
            anames.append(a.name)
        mount_acts = tuple(anames)
        base_quat = _quat_from_mat(R0)
        base = mount.add_body(name=f"{name}_base", quat=list(base_quat))
    else:
        base_quat = np.asarray(quat if quat is not None else (1.0, 0.0, 0.0, 0.0), dtype=float)
        base = parent.add_body(name=f"{name}_base", pos=list(pos), quat=list(base_quat))
    gc = 1.0 if free else 0.0
    base.gravcomp = gc
    px, py, pz = p.palm_size_m
    base.add_geom(
        name=f"{name}_palm",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[px / 2, py / 2, pz / 2],
        pos=[0, 0, pz / 2],
        mass=p.palm_mass_kg,
        rgba=[0.25, 0.25, 0.28, 1],
    )
    tcp_z = p.tcp_offset_m
    base.add_site(name=f"{name}_tcp", pos=[0, 0, tcp_z], size=[0.004, 0.004, 0.004], rgba=[1, 0, 0, 0.6])
    link_t = p.finger_thickness_m - p.pad_thickness_m
    fz = pz + p.finger_length_m / 2  # finger link centre along the approach
    fingers, joints, pads = [], [], []
    for side, sign in (("left", 1.0), ("right", -1.0)):
        f = base.add_body(name=f"{name}_finger_{side}", pos=[0, 0, 0])
        f.gravcomp = gc
        j = f.add_joint(
            name=f"{name}_finger_{side}_joint",
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=[0, sign, 0],
            range=[0.0, p.stroke_m / 2],
            damping=p.finger_damping,
            solref_limit=[0.004, 1.0],  # the default 0.02 lets the 40 N close squeeze 0.05 kg fingers past 0
        )
        f.add_geom(
            name=f"{name}_finger_{side}_link",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[p.pad_width_m / 2, link_t / 2, p.finger_length_m / 2],
            pos=[0, sign * (p.pad_thickness_m + link_t / 2), fz],
            mass=p.finger_mass_kg,
            rgba=[0.55, 0.55, 0.6, 1],
        )
        # the finger's rack in the body, at palm height, reaching stroke/2 inward: the gripper is never
        # wider at the palm than its open fingers (a 110 mm rigid body hit tall neighbours of small targets)
        inner, outer = -p.stroke_m / 2, p.finger_thickness_m
        f.add_geom(
            name=f"{name}_finger_{side}_rack",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[p.palm_size_m[0] / 2 * 0.9, (outer - inner) / 2, pz / 2 * 0.9],
            pos=[0, sign * (outer + inner) / 2, pz / 2],
            mass=0.01,
            rgba=[0.35, 0.35, 0.4, 1],
        )
        pad = f.add_geom(
            name=f"{name}_pad_{side}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[p.pad_width_m / 2, p.pad_thickness_m / 2, p.pad_height_m / 2],
            pos=[0, sign * p.pad_thickness_m / 2, tcp_z],
            mass=0.005,
            priority=p.pad_priority,
            condim=p.pad_condim,
            friction=list(p.pad_friction),
            solref=list(p.pad_solref),
            solimp=list(p.pad_solimp),
            rgba=[0.1, 0.1, 0.1, 1],
        )
        fingers.append(f.name)
        joints.append(j.name)
        pads.append(pad.name)
    spec.add_exclude(bodyname1=fingers[0], bodyname2=fingers[1])
    for f in fingers:  # (the parent filter does not apply where the base is welded to the world)
        spec.add_exclude(bodyname1=base.name, bodyname2=f)
    eq = spec.add_equality(
        name=f"{name}_mirror",
        type=mujoco.mjtEq.mjEQ_JOINT,
        name1=joints[1],
        name2=joints[0],
        data=[0, 1, 0, 0, 0] + [0] * 7,
    )
    eq.solref = [0.004, 1.0]
    tendon = spec.add_tendon(name=f"{name}_gap")
    for jn in joints:
        tendon.wrap_joint(jn, 1.0)
    act = spec.add_actuator(name=f"{name}_jaw", target=tendon.name, trntype=mujoco.mjtTrn.mjTRN_TENDON)
    act.set_to_position(kp=p.kp, kv=p.kv)
    act.ctrllimited = 1
    act.ctrlrange = [-p.close_overdrive_m, p.stroke_m]
    act.forcelimited = 1
    act.forcerange = [-p.force_n, p.force_n]
    return GripperHandle(
        name=name,
        params=p,
        tcp_site=f"{name}_tcp",
        actuator=act.name,
        finger_joints=(joints[0], joints[1]),
        pad_geoms=(pads[0], pads[1]),
        base_body=base.name,
        finger_bodies=(fingers[0], fingers[1]),
        free=free,
        mount_body=mount_body,
        mount_joints=mount_joints,
        mount_actuators=mount_acts,
        base_quat_in_mount=tuple(float(v) for v in base_quat),
    )


def _euler_zyx(R: np.ndarray) -> np.ndarray:
    """(yaw, pitch, roll) with R = Rz(yaw) Ry(pitch) Rx(roll)."""
    pitch = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    yaw = math.atan2(R[1, 0], R[0, 0])
    roll = math.atan2(R[2, 1], R[2, 2])
    return np.array([yaw, pitch, roll])


class GripperIO:
    """Commands and state of one gripper in a compiled model + data."""

    def __init__(self, handle: GripperHandle, model: mujoco.MjModel, data: mujoco.MjData):
        self.h, self.model, self.data = handle, model, data
        ids = mujoco.mjtObj

        def _id(kind, nm):
            i = mujoco.mj_name2id(model, kind, nm)
            if i < 0:
                raise KeyError(f"gripper element {nm!r} not in the compiled model (was add_gripper called?)")
            return i

        self.site_id = _id(ids.mjOBJ_SITE, handle.tcp_site)
        self.act_id = _id(ids.mjOBJ_ACTUATOR, handle.actuator)
        self.pad_ids = tuple(_id(ids.mjOBJ_GEOM, g) for g in handle.pad_geoms)
        self.finger_qadr = tuple(model.jnt_qposadr[_id(ids.mjOBJ_JOINT, j)] for j in handle.finger_joints)
        self.body_ids = {_id(ids.mjOBJ_BODY, b) for b in (handle.base_body, *handle.finger_bodies)}
        self.geom_ids = {g for g in range(model.ngeom) if model.geom_bodyid[g] in self.body_ids}
        self._geom_arr = np.array(sorted(self.geom_ids))
        if handle.free:
            self.mount_qadr = np.array(
                [model.jnt_qposadr[_id(ids.mjOBJ_JOINT, j)] for j in handle.mount_joints]
            )
            self.mount_dadr = np.array(
                [model.jnt_dofadr[_id(ids.mjOBJ_JOINT, j)] for j in handle.mount_joints]
            )
            self.mount_act = np.array([_id(ids.mjOBJ_ACTUATOR, a) for a in handle.mount_actuators])
            self.mount_pos0 = model.body_pos[_id(ids.mjOBJ_BODY, handle.mount_body)].copy()
            self.R_base_in_mount = _mat_from_quat(handle.base_quat_in_mount)

    # --- jaw -----------------------------------------------------------------------------------------
    def command_opening(self, width_m: float) -> None:
        """Servo the jaw gap to ``width_m`` (clipped to [0, stroke])."""
        self.data.ctrl[self.act_id] = float(np.clip(width_m, 0.0, self.h.params.stroke_m))

    def close(self) -> None:
        """Command a gap past contact: the force limit (``force_n``) sets the grip."""
        self.data.ctrl[self.act_id] = -self.h.params.close_overdrive_m

    def opening(self) -> float:
        """Current jaw gap (pad face to pad face) [m]."""
        return float(sum(self.data.qpos[a] for a in self.finger_qadr))

    def squeezing(self) -> bool:
        """The jaws are commanded to a gap below the current one: closing or gripping, not opened to release."""
        return float(self.data.ctrl[self.act_id]) < self.opening() - 1e-4

    def jaw_force(self) -> float:
        """Actuator force on the gap tendon [N] (negative = squeezing)."""
        return float(self.data.actuator_force[self.act_id])

    # --- contacts ------------------------------------------------------------------------------------
    def pad_contacts(self, body_id: int) -> tuple[bool, bool]:
        """(left, right): each pad touching a geom of ``body_id``."""
        m, d = self.model, self.data
        hit = [False, False]
        for c in d.contact[: d.ncon]:
            for k, pad in enumerate(self.pad_ids):
                other = c.geom2 if c.geom1 == pad else c.geom1 if c.geom2 == pad else -1
                if other >= 0 and m.geom_bodyid[other] == body_id:
                    hit[k] = True
        return hit[0], hit[1]

    def holds(self, body_id: int) -> bool:
        """Both pads in contact with ``body_id``."""
        return all(self.pad_contacts(body_id))

    def contacts(self) -> list[tuple[int, int, float]]:
        """(gripper geom, other geom, normal force [N]) for every contact between the gripper and the rest."""
        m, d = self.model, self.data
        out = []
        if d.ncon == 0:
            return out
        geom = np.asarray(d.contact.geom)[: d.ncon]  # (ncon, 2)
        mine = np.isin(geom, self._geom_arr)
        f6 = np.zeros(6)
        for i in np.flatnonzero(mine[:, 0] != mine[:, 1]):
            mujoco.mj_contactForce(m, d, int(i), f6)
            g1, g2 = int(geom[i, 0]), int(geom[i, 1])
            out.append((g1, g2, float(abs(f6[0]))) if mine[i, 0] else (g2, g1, float(abs(f6[0]))))
        return out

    # --- pose ----------------------------------------------------------------------------------------
    def tcp_pose(self) -> np.ndarray:
        """4x4 world pose of the TCP site."""
        T = np.eye(4)
        T[:3, :3] = self.data.site_xmat[self.site_id].reshape(3, 3)
        T[:3, 3] = self.data.site_xpos[self.site_id]
        return T

    def _mount_q(self, T_world_tcp: np.ndarray) -> np.ndarray:
        if not self.h.free:
            raise RuntimeError(
                "a mounted gripper moves with its arm: use the robot, not set_tcp_target/place"
            )
        T = np.asarray(T_world_tcp, dtype=float)
        R_mount = T[:3, :3] @ self.R_base_in_mount.T
        base_pos = T[:3, 3] - T[:3, :3] @ np.array([0.0, 0.0, self.h.params.tcp_offset_m])
        q = np.empty(6)
        q[:3] = base_pos - self.mount_pos0
        q[3:] = _euler_zyx(R_mount)
        return q

    def set_tcp_target(self, T_world_tcp: np.ndarray) -> None:
        """Free gripper: servo the base so the TCP goes to ``T_world_tcp`` (4x4 world)."""
        q = self._mount_q(T_world_tcp)
        cur = self.data.qpos[self.mount_qadr[3:]]
        q[3:] = cur + (q[3:] - cur + np.pi) % (2 * np.pi) - np.pi  # no unwinding through +-pi
        self.data.ctrl[self.mount_act] = q

    def place(self, T_world_tcp: np.ndarray) -> None:
        """Free gripper: teleport the TCP to ``T_world_tcp`` at rest (servo targets too), then mj_forward."""
        q = self._mount_q(T_world_tcp)
        self.data.qpos[self.mount_qadr] = q
        self.data.qvel[self.mount_dadr] = 0.0
        self.data.ctrl[self.mount_act] = q
        mujoco.mj_forward(self.model, self.data)

    def set_opening_now(self, width_m: float) -> None:
        """Set the jaw gap instantly (both fingers; also the servo target), for initial states."""
        w = float(np.clip(width_m, 0.0, self.h.params.stroke_m))
        for a in self.finger_qadr:
            self.data.qpos[a] = w / 2
        self.command_opening(w)
        mujoco.mj_forward(self.model, self.data)
