"""Exact limit checks for 3-5-3 trajectories: batched scale factors for the optimisers, and the final check.

For durations t = (t1, t2, t3) the smallest feasible time scale is

    k(t) = max( max|v| / v_max,  sqrt(max|a| / a_max),  max|v_tcp| / cap )

because multiplying every duration by k divides velocities by k and accelerations by k². The maxima
are exact: per segment, the ends plus the real roots of the next derivative (``polyroots``). Only the
TCP speed, which is not a polynomial, is sampled (documented at ``TcpSpeed``).

Position limits do not depend on the scale (the path shape is fixed by the ratios t1:t2:t3). The
cubic segments are monotonic by construction (h1 = θ0 + a13 τ³, h3 = θ3 + c (τ − t3)³), so only the
quintic can leave the joint range; the batch uses the Bernstein convex hull of the quintic as a cheap
sufficient test and the exact range (roots of the velocity) where the hull crosses a limit.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .limits import Limits
from .polyroots import replace_nearly_quadratic, unit_cubic_closed_form
from .trajectory353 import (
    _BERNSTEIN,
    Trajectory,
    build_rhs,
    closed_form_coefficients,
    piecewise_position_hull,
    position_range,
    quintic_weights,
    shape_extrema,
)

RTOL = 1e-9  # a limit counts as met when max <= limit · (1 + RTOL)
# |c3| <= 1e-4 (|c2| + |c1| + |c0|) for the scaled (c3, c2 / 3, c1 / 3, c0 / 2) as one dot product >= 0
_FLAT_WEIGHTS = np.array([-1.0, 3e-4, 3e-4, 2e-4])


@dataclass(frozen=True)
class TcpSpeed:
    """A TCP speed cap checked through forward kinematics along the path.

    ``speed_fn(q, dq) -> (N,)`` returns |J(q) dq| (the linear TCP speed for joint velocity dq), e.g.
    ``inference.kinematics.UR5.tcp_speed``. The TCP speed along a polynomial joint path is not a
    polynomial, so it is sampled: ``search_samples`` points per segment inside the optimisers and
    ``check_samples`` in the final check. It scales like a velocity (1/k), so it joins the closed form.
    """

    cap: float  # m/s
    speed_fn: Callable[[np.ndarray, np.ndarray], np.ndarray]
    search_samples: int = 16
    check_samples: int = 2000

    def ratio(self, coeffs: np.ndarray, durations: np.ndarray, samples: int) -> np.ndarray:
        """max TCP speed / cap for coeffs (P, 3, J, 6) and durations (P, 3) -> (P,)."""
        s = np.linspace(0.0, 1.0, samples)
        pw = s[:, None] ** np.arange(6)  # (S, 6)
        dpw = np.zeros_like(pw)
        dpw[:, 1:] = pw[:, :-1] * np.arange(1, 6)
        q = coeffs @ pw.T  # (P, 3, J, S)
        dq = coeffs @ dpw.T
        P, _, J, S = q.shape
        flat = lambda x: np.moveaxis(x, 2, -1).reshape(-1, J)  # noqa: E731
        speed = self.speed_fn(flat(q), flat(dq)).reshape(P, 3, S)  # |J dq/ds|
        return (speed.max(axis=-1) / durations).max(axis=-1) / self.cap


class BatchEvaluator:
    """Minimal feasible scale k(t) for many duration triples at once: the optimisers' fitness.

    The 14 × 14 system has a closed-form solution (``trajectory353.closed_form_coefficients``): the
    cubics are fixed by the waypoints alone, and the quintic's coefficients are linear in the features
    (1, r1, r1², r3, r3²) with r1 = t2 / t1, r3 = t2 / t3. So one small matmul per call gives, for all
    particles and joints, the quintic's derivative and Bernstein coefficients at once.

    The maxima stay exact. The cubic h1 = θ0 + d1 s³ has max |v| = 3|d1| / t1 and max |a| = 6|d1| / t1²
    (at the junction), likewise h3, and these are also the quintic's end values; the quintic's interior
    extrema lie at the roots of its second derivative (a cubic, closed form) for |v| and of its third
    (a quadratic) for |a|.
    """

    def __init__(self, waypoints, limits: Limits, tcp: TcpSpeed | None = None):
        self.limits = limits
        self.waypoints = q = limits.check_waypoints(waypoints)
        self.rhs = build_rhs(self.waypoints)  # (14, J)
        self.inv_v = 1.0 / limits.velocity
        self.inv_a = 1.0 / limits.acceleration
        self.tcp = tcp
        self.n_evaluations = 0
        J = self._J = q.shape[1]
        d1, d3 = np.abs(q[1] - q[0]), np.abs(q[3] - q[2])
        # cubic-segment maxima relative to the limits, (2 = v, a; 1): × 1/t1 (1/t1²) and 1/t3 (1/t3²)
        self._ends1 = np.array([(3.0 * d1 * self.inv_v).max(), (6.0 * d1 * self.inv_a).max()])[:, None]
        self._ends3 = np.array([(3.0 * d3 * self.inv_v).max(), (6.0 * d3 * self.inv_a).max()])[:, None]
        self._inv_lim = np.stack([self.inv_v, self.inv_a])[:, :, None]  # (2, J, 1)
        W = quintic_weights(q)[[0, 1, 3, 2, 4]]  # (5 features (1, r1, r3, r1², r3²), k0..k5, J)
        e = W[:, 1:] * np.arange(1, 6.0)[None, :, None]  # velocity in s: e1 + e2 s + .. + e5 s⁴
        f = e[:, 1:] * np.arange(1, 5.0)[None, :, None]  # acceleration: f2 + f3 s + f4 s² + f5 s³
        horner = np.zeros((5, 5, 2, J))  # (feature, power, velocity / acceleration, J)
        horner[:, :, 0], horner[:, :4, 1] = e, f
        f2, f3, f4, f5 = (f[:, i] for i in range(4))
        cubic = np.stack([f5, f4 / 3.0, f3 / 3.0, f2 / 2.0], axis=1)  # acceleration's roots, see below
        quad = np.stack([3.0 * f5, f4, f3], axis=1)  # jerk / 2 = (3 f5 s² + 2 f4 s + f3) / 2
        bern = np.einsum("fkj,ik->fij", W, _BERNSTEIN)  # (5, 6, J), θ1 in the limits below
        rows = np.concatenate([horner.reshape(5, 10, J), cubic, quad, bern], axis=1)  # (5, 23, J)
        self._weights = np.ascontiguousarray(rows.transpose(1, 2, 0).reshape(-1, 5))  # (23 J, 5)
        self._bern_lo = (limits.position_min - q[1])[:, None]  # (J, 1)
        self._bern_hi = (limits.position_max - q[1])[:, None]

    def __call__(self, durations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """durations (P, 3) -> (scale k (P,), position_ok (P,) bool). Feasible iff k <= 1 and position_ok."""
        t = np.asarray(durations, dtype=float)
        P, J = t.shape[0], self._J
        self.n_evaluations += P
        inv = (1.0 / t).T  # (3, P)
        feats = np.empty((5, P))
        feats[0] = 1.0
        np.multiply(t[:, 1], inv[::2], out=feats[1:3])  # r1 = t2 / t1, r3 = t2 / t3
        np.multiply(feats[1:3], feats[1:3], out=feats[3:])
        co = (self._weights @ feats).reshape(23, J, P)  # every row below, for all joints and particles
        # candidates (2 = velocity, acceleration; 4; J, P): the roots of the next derivative (a superset
        # of them, all inside [0, 1]); the quintic's end values are the cubics' maxima (``_ends``)
        s = np.empty((2, 4, J, P))
        b2, g2, g0 = co[15], co[14], co[16]  # jerk / 2 = g2 s² + 2 b2 s + g0, cancellation-free roots
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            unit_cubic_closed_form(*co[10:14], out=s[0])
            half = -(b2 + np.copysign(np.sqrt(b2 * b2 - g2 * g0), b2))
            np.divide(half, g2, out=s[1, 0])
            np.divide(g0, half, out=s[1, 1])  # NaN / inf where absent: clipped into [0, 1]
        # nearly quadratic accelerations (see unit_cubic_candidates): |c3| <= 1e-4 sum|c|, in one matmul
        flat = (_FLAT_WEIGHTS @ np.abs(co[10:14]).reshape(4, -1)).reshape(J, P) >= 0.0
        if flat.any():
            replace_nearly_quadratic(flat, *co[10:14], out=s[0])
        s[1, 2:] = 0.0
        np.fmin(np.fmax(s[1, :2], 0.0, out=s[1, :2]), 1.0, out=s[1, :2])
        h = co[:10].reshape(5, 2, 1, J, P)  # (power, v / a, 1, J, P)
        acc = h[4] * s + h[3]
        for k in (2, 1, 0):
            acc *= s
            acc += h[k]
        np.abs(acc, out=acc)
        ratio = np.empty((2, 3, P))  # (v, a) × (h1, h2, h3): max / limit in normalised time
        ratio[:, 0], ratio[:, 2] = self._ends1, self._ends3
        np.max(acc.max(axis=1) * self._inv_lim, axis=1, out=ratio[:, 1])
        ratio[0] *= inv
        ratio[1] *= inv * inv
        np.sqrt(ratio[1], out=ratio[1])  # acceleration scales with k²
        scale = ratio.max(axis=(0, 1))
        bern = co[17:]  # (6, J, P) Bernstein coefficients of the quintic, less θ1
        ok = ((bern >= self._bern_lo) & (bern <= self._bern_hi)).all(axis=(0, 1))
        if not ok.all():  # the hull is only sufficient: decide the rest exactly
            doubtful = np.flatnonzero(~ok)
            ok[doubtful] = self._position_ok(closed_form_coefficients(t[doubtful], self.waypoints))
        if self.tcp is not None:
            c = closed_form_coefficients(t, self.waypoints)
            scale = np.maximum(scale, self.tcp.ratio(c, t, self.tcp.search_samples))
        return scale, ok

    def _position_ok(self, c: np.ndarray) -> np.ndarray:
        """Exact position check of coefficients (n, 3, J, 6) (only the quintic can overshoot): the
        Bernstein hulls of 16 pieces decide almost every case (inside: fine; a piece's end value
        outside: a certain violation); the rest is decided from the roots of the velocity."""
        quintic = c[:, 1]  # (n, J, 6)
        pmin, pmax = self.limits.position_min, self.limits.position_max
        outer_lo, outer_hi, inner_lo, inner_hi = piecewise_position_hull(quintic)  # (n, J) each
        ok = ((outer_lo >= pmin) & (outer_hi <= pmax)).all(axis=1)
        certain_bad = ((inner_lo < pmin) | (inner_hi > pmax)).any(axis=1)
        doubtful = np.flatnonzero(~ok & ~certain_bad)
        if doubtful.size:
            lo, hi = position_range(quintic[doubtful])
            ok[doubtful] = ((lo >= pmin) & (hi <= pmax)).all(axis=1)
        return ok


@dataclass(frozen=True)
class Feasibility:
    """The exact check of one trajectory against the limits."""

    max_velocity: np.ndarray  # (J,) rad/s
    max_acceleration: np.ndarray  # (J,) rad/s²
    position_min: np.ndarray  # (J,) rad
    position_max: np.ndarray  # (J,) rad
    max_tcp_speed: float | None  # m/s, sampled (see TcpSpeed)
    scale: float  # the smallest k with which trajectory.scaled(k) meets velocity, acceleration and TCP limits
    violations: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.violations


def check(trajectory: Trajectory, limits: Limits, tcp: TcpSpeed | None = None) -> Feasibility:
    """Exact feasibility of ``trajectory``: |v|, |a| maxima and position range from derivative roots."""
    if trajectory.n_joints != limits.n_joints:
        raise ValueError(f"trajectory has {trajectory.n_joints} joints, the limits {limits.n_joints}")
    dv, da = shape_extrema(trajectory.coeffs)  # (3, J)
    t = trajectory.durations[:, None]
    vmax, amax = (dv / t).max(axis=0), (da / t**2).max(axis=0)
    lo, hi = position_range(trajectory.coeffs)
    tcp_ratio = None
    if tcp is not None:
        tcp_ratio = float(tcp.ratio(trajectory.coeffs[None], trajectory.durations[None], tcp.check_samples)[0])
    return feasibility(vmax, amax, lo.min(axis=0), hi.max(axis=0), limits, tcp, tcp_ratio)


def feasibility(
    vmax, amax, pmin, pmax, limits: Limits, tcp: TcpSpeed | None = None, tcp_ratio=None, noun: str = ""
) -> Feasibility:
    """The verdict on a trajectory's per-joint maxima (J,) and range against the limits: the smallest time
    scale that meets them and every violation (``noun``, e.g. "bound", names what the maxima are)."""
    scale = max(float((vmax / limits.velocity).max()), float(np.sqrt((amax / limits.acceleration).max())))
    tcp_max = None
    if tcp_ratio is not None:
        tcp_max, scale = tcp_ratio * tcp.cap, max(scale, tcp_ratio)
    bad = []
    for name, value, limit in (
        ("velocity", vmax, limits.velocity),
        ("acceleration", amax, limits.acceleration),
    ):
        for j in np.flatnonzero(value > limit * (1 + RTOL)):
            bad.append(f"joint {j} {(name + ' ' + noun).rstrip()} {value[j]:.6g} > {limit[j]:.6g}")
    tol = RTOL * np.maximum(1.0, np.abs(limits.position_max - limits.position_min))
    for j in np.flatnonzero((pmin < limits.position_min - tol) | (pmax > limits.position_max + tol)):
        bad.append(f"joint {j} position range [{pmin[j]:.6g}, {pmax[j]:.6g}] leaves the joint limits")
    if tcp_max is not None and tcp_max > tcp.cap * (1 + RTOL):
        bad.append(f"TCP speed {tcp_max:.6g} m/s > cap {tcp.cap:.6g} m/s")
    return Feasibility(vmax, amax, pmin, pmax, tcp_max, scale, bad)
