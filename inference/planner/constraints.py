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
from .polyroots import cubic_roots
from .trajectory353 import (
    Trajectory,
    build_rhs,
    position_hull,
    position_range,
    shape_extrema,
    solve_normalised,
    unpack,
)

RTOL = 1e-9  # a limit counts as met when max <= limit · (1 + RTOL)
_CUBIC_ROWS = np.array([0, 1, 2, 3, 10, 11, 12, 13])  # unknowns of h1 and h3
_SAMPLE_POWERS = np.linspace(0.0, 1.0, 16)[None, :] ** np.arange(6)[:, None]  # (6, 16)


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

    One batched 14 × 14 solve per call, then the exact |v| and |a| maxima from derivative roots.
    """

    def __init__(self, waypoints, limits: Limits, tcp: TcpSpeed | None = None):
        self.limits = limits
        self.waypoints = limits.check_waypoints(waypoints)
        self.rhs = build_rhs(self.waypoints)  # (14, J)
        self.inv_v = 1.0 / limits.velocity
        self.inv_a = 1.0 / limits.acceleration
        self.tcp = tcp
        self.n_evaluations = 0

    def __call__(self, durations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """durations (P, 3) -> (scale k (P,), position_ok (P,) bool). Feasible iff k <= 1 and position_ok."""
        t = np.asarray(durations, dtype=float)
        self.n_evaluations += t.shape[0]
        c = solve_normalised(t, self.rhs)  # (P, 14, J)
        P, _, J = c.shape
        # cubic segments h1, h3: p' quadratic (vertex at s = -c2 / 3c3), p'' linear (extrema at the ends)
        cub = c[:, _CUBIC_ROWS].reshape(P, 2, 4, J)
        c1, c2, c3 = cub[:, :, 1], cub[:, :, 2], cub[:, :, 3]  # (P, 2, J)
        vertex = np.minimum(np.maximum(-c2 / np.where(c3 == 0, np.inf, 3.0 * c3), 0.0), 1.0)
        dv_cub = np.maximum(
            np.maximum(np.abs(c1), np.abs(c1 + 2.0 * c2 + 3.0 * c3)),
            np.abs(c1 + vertex * (2.0 * c2 + 3.0 * c3 * vertex)),
        )
        da_cub = np.maximum(np.abs(2.0 * c2), np.abs(2.0 * c2 + 6.0 * c3))
        # quintic h2: extrema of p' at roots of p'' (cubic), of p'' at roots of p''' (quadratic)
        k1, k2, k3, k4, k5 = (c[:, 4 + i] for i in range(1, 6))  # (P, J)
        s = cubic_roots(20.0 * k5, 12.0 * k4, 6.0 * k3, 2.0 * k2)  # (P, J, 3)
        s = np.where((s >= 0.0) & (s <= 1.0), s, 0.0)  # absent / outside -> the end s = 0, a candidate anyway
        e1, e2, e3, e4, e5 = (x[..., None] for x in (k1, 2.0 * k2, 3.0 * k3, 4.0 * k4, 5.0 * k5))
        dv_q = np.abs(e1 + s * (e2 + s * (e3 + s * (e4 + s * e5)))).max(axis=-1)
        dv_q = np.maximum(
            np.maximum(dv_q, np.abs(k1)), np.abs(k1 + 2.0 * k2 + 3.0 * k3 + 4.0 * k4 + 5.0 * k5)
        )
        a, b, cc = 10.0 * k5, 4.0 * k4, k3  # p''' / 6 = a s² + b s + cc, roots in the cancellation-free form
        disc = b * b - 4.0 * a * cc
        half = -0.5 * (b + np.copysign(np.sqrt(np.maximum(disc, 0.0)), b))
        # a or half = 0: that root runs off to ±inf / NaN and fails the [0, 1] test below
        with np.errstate(divide="ignore", invalid="ignore"):
            r1, r2 = half / a, cc / half
        f2, f3, f4, f5 = 2.0 * k2, 6.0 * k3, 12.0 * k4, 20.0 * k5  # p'' = f2 + f3 s + f4 s² + f5 s³
        da_q = np.maximum(np.abs(f2), np.abs(f2 + f3 + f4 + f5))
        for r in (r1, r2):
            r = np.where((r >= 0.0) & (r <= 1.0) & (disc >= 0.0), r, 0.0)
            da_q = np.maximum(da_q, np.abs(f2 + r * (f3 + r * (f4 + r * f5))))
        # physical maxima relative to the limits
        tc, t2 = t[:, ::2, None], t[:, 1, None]
        v_ratio = np.maximum(
            (dv_cub / tc * self.inv_v).max(axis=(1, 2)), (dv_q / t2 * self.inv_v).max(axis=1)
        )
        a_ratio = np.maximum(
            (da_cub / (tc * tc) * self.inv_a).max(axis=(1, 2)), (da_q / (t2 * t2) * self.inv_a).max(axis=1)
        )
        scale = np.maximum(v_ratio, np.sqrt(a_ratio))
        if self.tcp is not None:
            scale = np.maximum(scale, self.tcp.ratio(unpack(c), t, self.tcp.search_samples))
        return scale, self._position_ok(c)

    def _position_ok(self, c: np.ndarray) -> np.ndarray:
        quintic = np.swapaxes(c[:, 4:10], 1, 2)  # (P, J, 6)
        lo, hi = position_hull(quintic)
        inside = (lo >= self.limits.position_min) & (hi <= self.limits.position_max)
        ok = inside.all(axis=1)
        if not ok.all():  # the hull is only sufficient: a sampled overshoot is a certain violation,
            doubtful = np.flatnonzero(~ok)  # the rest is decided exactly
            samples = quintic[doubtful] @ _SAMPLE_POWERS  # (n, J, 16)
            certain = (
                (samples < self.limits.position_min[:, None]) | (samples > self.limits.position_max[:, None])
            ).any(axis=(1, 2))
            doubtful = doubtful[~certain]
            if doubtful.size:
                lo, hi = position_range(quintic[doubtful])
                ok[doubtful] = ((lo >= self.limits.position_min) & (hi <= self.limits.position_max)).all(
                    axis=1
                )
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
    pmin, pmax = lo.min(axis=0), hi.max(axis=0)
    scale = max(float((vmax / limits.velocity).max()), float(np.sqrt((amax / limits.acceleration).max())))
    tcp_max = None
    if tcp is not None:
        ratio = float(tcp.ratio(trajectory.coeffs[None], trajectory.durations[None], tcp.check_samples)[0])
        tcp_max, scale = ratio * tcp.cap, max(scale, ratio)
    bad = []
    for name, value, limit in (
        ("velocity", vmax, limits.velocity),
        ("acceleration", amax, limits.acceleration),
    ):
        for j in np.flatnonzero(value > limit * (1 + RTOL)):
            bad.append(f"joint {j} {name} {value[j]:.6g} > {limit[j]:.6g}")
    tol = RTOL * np.maximum(1.0, np.abs(limits.position_max - limits.position_min))
    for j in np.flatnonzero((pmin < limits.position_min - tol) | (pmax > limits.position_max + tol)):
        bad.append(f"joint {j} position range [{pmin[j]:.6g}, {pmax[j]:.6g}] leaves the joint limits")
    if tcp_max is not None and tcp_max > tcp.cap * (1 + RTOL):
        bad.append(f"TCP speed {tcp_max:.6g} m/s > cap {tcp.cap:.6g} m/s")
    return Feasibility(vmax, amax, pmin, pmax, tcp_max, scale, bad)
