"""The UR5 (CB3) in MuJoCo, written here from its DH parameters, added to the cell's ``MjSpec``; plus the
dispensing box.

Kinematics (REFERENCE.md "UR5 (CB3)"): a chain of bodies; body k (k = 1..6) carries the z-hinge of joint k
and sits in its parent at the fixed DH transform of the previous link, pos = (a_{k-1}, 0, d_{k-1}) and the
axis-angle alpha_{k-1} about x. So body k's frame is DH frame k-1 turned by theta_k, and the flange body
(pos (a_6, 0, d_6), alpha_6, no joint) is DH frame 6: the MJCF joint angles ARE the DH angles of
``inference.kinematics.UR5`` and the flange/TCP match its FK to machine precision.

Dynamics (UR's published "parameters for calculations of kinematics and dynamics", UR5):
link masses 3.7, 8.393, 2.33, 1.219, 1.219, 0.1879 kg with their centres of mass in the DH frames; the
inertia tensors (which UR does not publish) are solid cylinders of the link's size about its centre of mass,
as the ROS ur_description model does. Collision capsules have the real arm's radii (shoulder/elbow housings
0.06 m, upper arm 0.054, forearm 0.04, wrist housings 0.045, base 0.075, flange disc 0.0315) and the real
link offsets along the joint axes (upper arm 0.13585 m, forearm 0.01615 m from the DH plane). Joints:
+-360 deg, armature (reflected rotor inertia) and viscous damping from conf/robot/ur5.yaml; one torque motor
per joint (gear 1, limited to the UR5's 150/150/150/28/28/28 N m), driven by ``inference.sim.controller``.

The arm's geoms collide with the cell (table, tray, box, drugs) but not with each other (contype 2,
conaffinity 1): the planner does not model self-collision and the cell never needs it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim_datagen import gl  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)

from ..cell_layout import BoxSpec, CellLayout
from ..kinematics import UR5_A, UR5_ALPHA, UR5_D

import mujoco  # noqa: E402  isort: skip

LINKS = ("shoulder", "upper_arm", "forearm", "wrist_1", "wrist_2", "wrist_3")
JOINTS = ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3")
MASS_KG = (3.7, 8.393, 2.33, 1.219, 1.219, 0.1879)
# centre of mass of link k in DH frame k (UR's table)
COM_DH = (
    (0.0, -0.02561, 0.00193),
    (0.2125, 0.0, 0.11336),
    (0.15, 0.0, 0.0265),
    (0.0, -0.0018, 0.01634),
    (0.0, 0.0018, 0.01634),
    (0.0, 0.0, -0.001159),
)
UPPER_ARM_OFFSET = 0.13585  # upper-arm tube from the DH plane, along the shoulder-lift axis
FOREARM_OFFSET = 0.13585 - 0.1197  # forearm tube (= 0.01615)
# collision capsules of link k: (radius, end point A, end point B) in DH frame k
CAPSULES_DH = (
    (  # shoulder: the column above the base, then the shoulder-lift housing along z1
        (0.06, (0.0, -0.02, 0.0), (0.0, 0.0, 0.0)),
        (0.06, (0.0, 0.0, 0.0), (0.0, 0.0, 0.12)),
    ),
    (  # upper arm tube (shoulder at x2 = -a2) and the elbow housing about z2
        (0.054, (-UR5_A[1], 0.0, UPPER_ARM_OFFSET), (0.0, 0.0, UPPER_ARM_OFFSET)),
        (0.06, (0.0, 0.0, FOREARM_OFFSET + 0.01), (0.0, 0.0, UPPER_ARM_OFFSET - 0.01)),
    ),
    (  # forearm tube (elbow at x3 = -a3) and the wrist-1 housing about z3
        (0.04, (-UR5_A[2], 0.0, FOREARM_OFFSET), (0.0, 0.0, FOREARM_OFFSET)),
        (0.045, (0.0, 0.0, 0.01), (0.0, 0.0, 0.07)),
    ),
    ((0.045, (0.0, 0.0, 0.0), (0.0, 0.0, 0.05)),),  # wrist-2 housing about z4
    ((0.045, (0.0, 0.0, 0.0), (0.0, 0.0, 0.035)),),  # wrist-3 housing about z5, up to the flange
    (),  # wrist 3: the flange disc, added separately
)
# inertia cylinders of link k: (radius, length, axis in DH frame k)
INERTIA_CYLINDERS = (
    (0.06, 0.15, (0.0, 0.0, 1.0)),
    (0.054, 0.425, (1.0, 0.0, 0.0)),
    (0.04, 0.39225, (1.0, 0.0, 0.0)),
    (0.045, 0.12, (0.0, 0.0, 1.0)),
    (0.045, 0.12, (0.0, 0.0, 1.0)),
    (0.0315, 0.02, (0.0, 0.0, 1.0)),
)
BASE_RADIUS = 0.075
BASE_HEIGHT = 0.086
FLANGE_RADIUS = 0.0315
FLANGE_THICKNESS = 0.01
ARM_CONTYPE, ARM_CONAFFINITY = 2, 1  # collides with the cell's default geoms, never with itself
TORQUE_LIMIT = (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)
ARM_RGBA = (0.7, 0.72, 0.75, 1.0)
JOINT_RGBA = (0.2, 0.45, 0.75, 1.0)


def dh_fixed(i: int) -> np.ndarray:
    """The fixed part of DH link i: Tz(d_i) Tx(a_i) Rx(alpha_i) (4x4)."""
    ca, sa = np.cos(UR5_ALPHA[i]), np.sin(UR5_ALPHA[i])
    T = np.eye(4)
    T[:3, :3] = [[1, 0, 0], [0, ca, -sa], [0, sa, ca]]
    T[:3, 3] = (UR5_A[i], 0.0, UR5_D[i])
    return T


def _x_quat(alpha: float) -> list[float]:
    return [float(np.cos(alpha / 2)), float(np.sin(alpha / 2)), 0.0, 0.0]


def _cylinder_inertia(m: float, r: float, length: float, axis) -> np.ndarray:
    u = np.asarray(axis, dtype=float)
    u = u / np.linalg.norm(u)
    uu = np.outer(u, u)
    return m * r * r / 2 * uu + m * (3 * r * r + length * length) / 12 * (np.eye(3) - uu)


@dataclass
class ArmHandle:
    """Names of the arm's elements inside the compiled model."""

    prefix: str
    base_body: str
    link_bodies: tuple[str, ...]
    joints: tuple[str, ...]
    actuators: tuple[str, ...]
    flange_body: str
    flange_site: str
    tcp_site: str  # the TCP from conf/robot/ur5.yaml tool_offset (the gripper's own TCP site must coincide)


def add_ur5(spec: mujoco.MjSpec, layout: CellLayout, prefix: str = "ur5") -> tuple[ArmHandle, mujoco.MjsBody]:
    """Add the arm at ``layout.T_world_base``; returns its handle and the flange body (mount the gripper on it)."""
    joints_cfg = layout.joints
    limit_deg = float(joints_cfg.get("position_limit_deg", 360.0))
    # hinge ranges are in the spec's angle unit (MjSpec defaults to degrees)
    limit = limit_deg if spec.compiler.degree else float(np.deg2rad(limit_deg))
    torque = tuple(float(v) for v in joints_cfg.get("torque_limit_nm", TORQUE_LIMIT))
    armature = tuple(float(v) for v in joints_cfg.get("armature", (0.1,) * 3 + (0.02,) * 3))
    damping = tuple(float(v) for v in joints_cfg.get("damping", (1.0,) * 3 + (0.2,) * 3))
    spec.add_material(name=f"{prefix}_mat", rgba=list(ARM_RGBA), specular=0.3, shininess=0.3)
    spec.add_material(name=f"{prefix}_joint_mat", rgba=list(JOINT_RGBA), specular=0.3, shininess=0.3)

    T = layout.T_world_base
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, T[:3, :3].reshape(-1))
    base = spec.worldbody.add_body(name=f"{prefix}_base", pos=list(T[:3, 3]), quat=list(quat))
    geom_kw = dict(contype=ARM_CONTYPE, conaffinity=ARM_CONAFFINITY)
    base.add_geom(
        name=f"{prefix}_base_geom",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[BASE_RADIUS, BASE_HEIGHT / 2, 0],
        pos=[0, 0, BASE_HEIGHT / 2],
        material=f"{prefix}_joint_mat",
        mass=4.0,
        **geom_kw,
    )
    if layout.mount_plate and T[2, 3] > 1e-6:
        table_z = -layout.box.floor_thickness_m  # the table top (world), = -tray floor thickness
        h = T[2, 3] - table_z
        if h > 0:
            base.add_geom(
                name=f"{prefix}_mount_plate",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[0.1, 0.1, h / 2],
                pos=[0, 0, -h / 2],
                rgba=[0.3, 0.3, 0.32, 1],
                mass=5.0,
                **geom_kw,
            )

    parent, bodies, jnames, anames = base, [], [], []
    fixed = np.eye(4)  # DH fixed transform of the previous link (identity before joint 1)
    for k in range(6):
        pos = fixed[:3, 3]
        alpha = UR5_ALPHA[k - 1] if k > 0 else 0.0
        body = parent.add_body(name=f"{prefix}_{LINKS[k]}", pos=list(pos), quat=_x_quat(alpha))
        F = dh_fixed(k)  # body k frame -> DH frame k
        com = (F @ np.r_[COM_DH[k], 1.0])[:3]
        r, length, axis = INERTIA_CYLINDERS[k]
        inertia = _cylinder_inertia(MASS_KG[k], r, length, F[:3, :3] @ np.asarray(axis))
        body.explicitinertial = True
        body.mass = MASS_KG[k]
        body.ipos = list(com)
        body.fullinertia = [
            inertia[0, 0],
            inertia[1, 1],
            inertia[2, 2],
            inertia[0, 1],
            inertia[0, 2],
            inertia[1, 2],
        ]
        j = body.add_joint(
            name=f"{prefix}_{JOINTS[k]}",
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[0, 0, 1],
            range=[-limit, limit],
            armature=armature[k],
            damping=damping[k],
        )
        j.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        for c, (radius, a, b) in enumerate(CAPSULES_DH[k]):
            pa, pb = (F @ np.r_[a, 1.0])[:3], (F @ np.r_[b, 1.0])[:3]
            body.add_geom(
                name=f"{prefix}_{LINKS[k]}_geom{c}",
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                fromto=[*pa, *pb],
                size=[radius, 0, 0],
                material=f"{prefix}_joint_mat" if radius >= 0.045 else f"{prefix}_mat",
                mass=0.0,
                **geom_kw,
            )
        act = spec.add_actuator(name=f"{prefix}_{JOINTS[k]}_motor", target=j.name)
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_motor()
        act.gear = [1.0, 0, 0, 0, 0, 0]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = [-torque[k], torque[k]]
        bodies.append(body.name)
        jnames.append(j.name)
        anames.append(act.name)
        parent, fixed = body, F
    # the flange: DH frame 6 (no joint), the gripper's parent
    flange = parent.add_body(name=f"{prefix}_flange", pos=list(fixed[:3, 3]), quat=_x_quat(UR5_ALPHA[5]))
    flange.add_geom(
        name=f"{prefix}_flange_geom",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[FLANGE_RADIUS, FLANGE_THICKNESS / 2, 0],
        pos=[0, 0, -FLANGE_THICKNESS / 2],
        material=f"{prefix}_mat",
        mass=0.0,
        **geom_kw,
    )
    flange.add_site(name=f"{prefix}_flange_site", size=[0.005] * 3, rgba=[0, 0, 1, 0.5])
    flange.add_site(
        name=f"{prefix}_tcp", pos=list(layout.tool_offset), size=[0.004] * 3, rgba=[0, 1, 0, 0.5], group=4
    )
    handle = ArmHandle(
        prefix=prefix,
        base_body=base.name,
        link_bodies=tuple(bodies),
        joints=tuple(jnames),
        actuators=tuple(anames),
        flange_body=flange.name,
        flange_site=f"{prefix}_flange_site",
        tcp_site=f"{prefix}_tcp",
    )
    return handle, flange


def add_dispensing_box(spec: mujoco.MjSpec, box: BoxSpec, name: str = "box") -> list[str]:
    """An open-top box (floor + four walls) on the table; returns its geom names. ``box.centre_world`` is the
    centre of the inner floor's top surface."""
    T = box.T_world_box
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, T[:3, :3].reshape(-1))
    body = spec.worldbody.add_body(name=name, pos=list(T[:3, 3]), quat=list(quat))
    spec.add_material(name=f"{name}_mat", rgba=[*box.rgb, 1.0], specular=0.05, shininess=0.1)
    sx, sy = box.inner_size_m
    t, h, ft = box.wall_thickness_m, box.wall_height_m, box.floor_thickness_m
    parts = [
        ("floor", [sx / 2 + t, sy / 2 + t, ft / 2], [0, 0, -ft / 2]),
        ("wall_xp", [t / 2, sy / 2 + t, h / 2], [sx / 2 + t / 2, 0, h / 2]),
        ("wall_xn", [t / 2, sy / 2 + t, h / 2], [-sx / 2 - t / 2, 0, h / 2]),
        ("wall_yp", [sx / 2, t / 2, h / 2], [0, sy / 2 + t / 2, h / 2]),
        ("wall_yn", [sx / 2, t / 2, h / 2], [0, -sy / 2 - t / 2, h / 2]),
    ]
    names = []
    for part, size, pos in parts:
        g = body.add_geom(
            name=f"{name}_{part}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=size,
            pos=pos,
            material=f"{name}_mat",
            friction=[0.5, 0.005, 0.001],
        )
        names.append(g.name)
    return names


__all__ = ["ArmHandle", "add_dispensing_box", "add_ur5", "dh_fixed", "JOINTS", "LINKS", "MASS_KG"]
