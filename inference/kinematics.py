"""UR5 (CB3) kinematics: DH forward kinematics, the analytic inverse with all 8 solutions, and TCP speed.

Standard DH (REFERENCE.md): T_i = Rz(θ_i) · Tz(d_i) · Tx(a_i) · Rx(α_i) with
d = (0.089159, 0, 0, 0.10915, 0.09465, 0.0823), a = (0, −0.425, −0.39225, 0, 0, 0),
α = (π/2, 0, 0, π/2, −π/2, 0). A configurable tool transform (flange -> TCP) sits after joint 6.

The inverse follows the classic closed form for the UR geometry (three parallel middle axes):
θ1 from the wrist centre (2 branches), θ5 from the flange position (2), θ6 from the orientation,
θ3 from the planar 2-link problem (2, elbow up/down), then θ2 and θ4: 2 × 2 × 2 = 8 solutions.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

UR5_D = (0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823)
UR5_A = (0.0, -0.425, -0.39225, 0.0, 0.0, 0.0)
UR5_ALPHA = (np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0)


class IKError(ValueError):
    """The pose cannot be reached (outside the workspace or no solution within the joint limits)."""


def dh_transform(theta, d: float, a: float, alpha: float) -> np.ndarray:
    """Standard DH link transform(s): theta (...,) -> (..., 4, 4)."""
    theta = np.asarray(theta, dtype=float)
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    T = np.zeros(theta.shape + (4, 4))
    T[..., 0, 0], T[..., 0, 1], T[..., 0, 2], T[..., 0, 3] = ct, -st * ca, st * sa, a * ct
    T[..., 1, 0], T[..., 1, 1], T[..., 1, 2], T[..., 1, 3] = st, ct * ca, -ct * sa, a * st
    T[..., 2, 1], T[..., 2, 2], T[..., 2, 3] = sa, ca, d
    T[..., 3, 3] = 1.0
    return T


def tool_transform(offset=(0.0, 0.0, 0.0)) -> np.ndarray:
    """A pure translation flange -> TCP (metres, in the flange frame)."""
    T = np.eye(4)
    T[:3, 3] = np.asarray(offset, dtype=float).reshape(3)
    return T


def pose(position, rotation=None) -> np.ndarray:
    """4 × 4 homogeneous transform from a position and a 3 × 3 rotation (identity by default)."""
    T = np.eye(4)
    T[:3, 3] = position
    if rotation is not None:
        T[:3, :3] = rotation
    return T


def rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def top_down(yaw: float) -> np.ndarray:
    """Rotation of a tool pointing straight down (tool z = −base z), turned by ``yaw`` about base z."""
    return rot_z(yaw) @ np.diag([1.0, -1.0, -1.0])


@dataclass
class UR5:
    """UR5 CB3 kinematics with a tool transform ``tool`` (flange -> TCP)."""

    d: tuple = UR5_D
    a: tuple = UR5_A
    alpha: tuple = UR5_ALPHA
    tool: np.ndarray = field(default_factory=lambda: np.eye(4))

    @classmethod
    def with_tool_offset(cls, offset) -> UR5:
        return cls(tool=tool_transform(offset))

    # -- forward ------------------------------------------------------------------------------------
    def frames(self, q) -> np.ndarray:
        """Base-frame transforms of frames 0..6 and the TCP: q (..., 6) -> (..., 8, 4, 4)."""
        q = np.asarray(q, dtype=float)
        if q.shape[-1] != 6:
            raise ValueError(f"UR5 kinematics: expected 6 joint values, got shape {q.shape}")
        out = np.empty(q.shape[:-1] + (8, 4, 4))
        T = np.broadcast_to(np.eye(4), q.shape[:-1] + (4, 4))
        out[..., 0, :, :] = T
        for i in range(6):
            T = T @ dh_transform(q[..., i], self.d[i], self.a[i], self.alpha[i])
            out[..., i + 1, :, :] = T
        out[..., 7, :, :] = T @ self.tool
        return out

    def forward(self, q) -> np.ndarray:
        """TCP pose(s) in the base frame: q (..., 6) -> (..., 4, 4)."""
        return self.frames(q)[..., 7, :, :]

    def tcp_velocity(self, q, dq) -> np.ndarray:
        """Linear TCP velocity J_v(q) dq (geometric Jacobian, z_i × (p − o_i)): (..., 6) x2 -> (..., 3)."""
        F = self.frames(q)
        z = F[..., :6, :3, 2]  # joint i turns about z of frame i (i = 0..5)
        o = F[..., :6, :3, 3]
        p = F[..., 7:8, :3, 3]
        cols = np.cross(z, p - o)  # (..., 6, 3)
        return np.einsum("...ij,...i->...j", cols, np.asarray(dq, dtype=float))

    def tcp_speed(self, q, dq) -> np.ndarray:
        """|TCP linear velocity| (m/s per unit of dq): (N, 6) x2 -> (N,)."""
        return np.linalg.norm(self.tcp_velocity(q, dq), axis=-1)

    # -- inverse ------------------------------------------------------------------------------------
    def inverse(self, target: np.ndarray) -> np.ndarray:
        """All analytic solutions for a TCP pose (4 × 4) -> (n <= 8, 6), angles in (−π, π].

        Raises IKError when the pose is out of reach.
        """
        d1, _, _, d4, d5, d6 = self.d
        a2, a3 = self.a[1], self.a[2]
        T06 = np.asarray(target, dtype=float) @ np.linalg.inv(self.tool)  # flange pose
        p05 = T06 @ np.array([0.0, 0.0, -d6, 1.0])
        r = np.hypot(p05[0], p05[1])
        if r < abs(d4):
            raise IKError(f"IK: the wrist centre is within {abs(d4):.4f} m of the base axis (r = {r:.4f} m)")
        T60 = np.linalg.inv(T06)
        solutions = []
        for s1 in (1.0, -1.0):
            th1 = np.arctan2(p05[1], p05[0]) + s1 * np.arccos(np.clip(d4 / r, -1, 1)) + np.pi / 2
            c1, sn1 = np.cos(th1), np.sin(th1)
            c5 = (T06[0, 3] * sn1 - T06[1, 3] * c1 - d4) / d6
            if abs(c5) > 1 + 1e-9:
                continue
            for s5 in (1.0, -1.0):
                th5 = s5 * np.arccos(np.clip(c5, -1, 1))
                sn5 = np.sin(th5)
                if abs(sn5) < 1e-9:
                    th6 = 0.0  # wrist singularity: θ4 + θ6 is what matters, pick θ6 = 0
                else:
                    th6 = np.arctan2(
                        (-T60[1, 0] * sn1 + T60[1, 1] * c1) / sn5, (T60[0, 0] * sn1 - T60[0, 1] * c1) / sn5
                    )
                T01 = dh_transform(th1, self.d[0], self.a[0], self.alpha[0])
                T45 = dh_transform(th5, self.d[4], self.a[4], self.alpha[4])
                T56 = dh_transform(th6, self.d[5], self.a[5], self.alpha[5])
                T14 = np.linalg.inv(T01) @ T06 @ np.linalg.inv(T45 @ T56)
                # T14 = T12 T23 T34: joints 2 and 3 turn about parallel z axes, so the TCP-side origin is
                # the planar 2-link point (a2 c2 + a3 c23, a2 s2 + a3 s23) in the x-y plane of frame 1
                px, py = T14[0, 3], T14[1, 3]
                dist2 = px * px + py * py
                c3 = (dist2 - a2 * a2 - a3 * a3) / (2 * a2 * a3)
                if abs(c3) > 1 + 1e-9:
                    continue
                for s3 in (1.0, -1.0):
                    th3 = s3 * np.arccos(np.clip(c3, -1, 1))
                    th2 = np.arctan2(py, px) - np.arctan2(a3 * np.sin(th3), a2 + a3 * np.cos(th3))
                    T13 = dh_transform(th2, self.d[1], a2, self.alpha[1]) @ dh_transform(
                        th3, self.d[2], a3, self.alpha[2]
                    )
                    T34 = np.linalg.inv(T13) @ T14
                    th4 = np.arctan2(T34[1, 0], T34[0, 0])
                    solutions.append([th1, th2, th3, th4, th5, th6])
        if not solutions:
            raise IKError("IK: the pose is out of reach of the UR5 (no real solution)")
        q = np.asarray(solutions)
        return np.angle(np.exp(1j * q))  # wrap to (−π, π]

    def nearest(
        self, target: np.ndarray, reference, position_min=-2 * np.pi, position_max=2 * np.pi
    ) -> np.ndarray:
        """The IK solution closest (L2 in joint space) to ``reference``, each joint moved by ±2π to the
        equivalent angle nearest the reference inside the limits. Raises IKError if none fits."""
        return choose_nearest(self.inverse(target), reference, position_min, position_max)


def choose_nearest(solutions, reference, position_min=-2 * np.pi, position_max=2 * np.pi) -> np.ndarray:
    """Pick from ``solutions`` (n, J) the one nearest ``reference`` (J,), unwrapping by multiples of 2π."""
    sol = np.asarray(solutions, dtype=float)
    ref = np.asarray(reference, dtype=float)
    lo = np.broadcast_to(np.asarray(position_min, dtype=float), ref.shape)
    hi = np.broadcast_to(np.asarray(position_max, dtype=float), ref.shape)
    shifted = sol + 2 * np.pi * np.round((ref - sol) / (2 * np.pi))  # nearest 2π-equivalent
    for _ in range(2):  # bring back inside the limits if the nearest copy lies outside
        shifted = np.where(shifted > hi, shifted - 2 * np.pi, shifted)
        shifted = np.where(shifted < lo, shifted + 2 * np.pi, shifted)
    ok = np.all((shifted >= lo - 1e-12) & (shifted <= hi + 1e-12), axis=1)
    if not ok.any():
        raise IKError("IK: no solution lies within the joint limits")
    cost = np.where(ok, np.linalg.norm(shifted - ref, axis=1), np.inf)
    return shifted[int(np.argmin(cost))]
