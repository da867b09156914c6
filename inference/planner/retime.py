"""Time-optimal retiming of a planned path: the 3-5-3's geometry, flown as fast as the limits allow.

Not in the paper. The 3-5-3 planner (paper, "Framework for robotic arm trajectory planning") chooses three
segment times, and the polynomials' fixed velocity shape then meets the 250 mm/s TCP cap at a single instant:
a pick's motions average 0.13-0.16 m/s (issue 10, ``outputs/cycle/plan_study.py``). Keeping the path q(s)
(s = the 3-5-3's own time) and choosing a new time law s(t) lets every instant run against its binding limit.
This is the path-parametrisation method of TOPP-RA (Pham & Pham, 2018), on a grid:

- N + 1 grid points s_i (the 3-5-3's knots among them), x_i = ṡ_i² and a constant path acceleration u_i on each
  interval, so x_{i+1} = x_i + 2 u_i Δs_i and s(τ) is quadratic in time on each interval;
- the joint velocity |q'| ṡ and the TCP speed |J q'| ṡ bound x_i; the joint acceleration q' u + q'' x is
  bounded at both ends of each interval (linear in (u_i, x_i));
- a backward pass computes, per grid point, the largest x from which the end (at rest) stays reachable (the
  controllable set; a two-variable LP, solved by Fourier-Motzkin elimination of u); a forward pass from rest
  takes the largest u that stays inside those sets.

The result is certified, not sampled: on an interval q(τ) = q(s(τ)) is a polynomial (degree ≤ 10), and the
Bernstein hull of its velocity and acceleration bounds them on the whole interval. A plan whose bound exceeds
a limit is slowed down uniformly (ṡ / k, u / k²) until it does not. The TCP speed is sampled, like the
3-5-3's own check (``constraints.TcpSpeed``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .constraints import Feasibility, TcpSpeed, check, feasibility
from .limits import Limits
from .planner import PlanningError
from .trajectory353 import Trajectory, _bernstein_matrix, position_range, sample_at_rate

MAX_DEGREE = 10  # a quintic in s composed with a quadratic s(τ)
_BERN_V, _BERN_A = _bernstein_matrix(MAX_DEGREE - 1), _bernstein_matrix(MAX_DEGREE - 2)


@dataclass(frozen=True)
class Retimed:
    """``path`` (a 3-5-3) flown along the time law s(t) given on a grid: a trajectory like ``Trajectory``
    (``duration``, ``knots``, ``sample``, ``sample_at_rate``, ``scaled``)."""

    path: Trajectory
    s: np.ndarray  # (N+1,) path parameter at the grid points (seconds of the 3-5-3)
    sdot: np.ndarray  # (N+1,) ds/dt there
    u: np.ndarray  # (N,) d²s/dt² on each interval
    t: np.ndarray  # (N+1,) time at the grid points
    knot_index: np.ndarray  # (4,) grid indices of the 3-5-3's knots

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    @property
    def n_joints(self) -> int:
        return self.path.n_joints

    @property
    def waypoints(self) -> np.ndarray:
        return self.path.waypoints

    @property
    def knots(self) -> np.ndarray:
        """The times at which the path passes its four waypoints (start, lift-off, set-down, goal)."""
        return self.t[self.knot_index]

    def scaled(self, k: float) -> Retimed:
        """The same path and time law, k times slower (velocity / k, acceleration / k²)."""
        k = float(k)
        return Retimed(self.path, self.s, self.sdot / k, self.u / k**2, self.t * k, self.knot_index)

    def path_time(self, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(s, ṡ, s̈) at ``times`` (N,), held at the ends outside [0, T]."""
        t = np.clip(np.asarray(times, dtype=float).reshape(-1), 0.0, self.duration)
        i = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.u.size - 1)
        tau = t - self.t[i]
        s = np.clip(self.s[i] + self.sdot[i] * tau + 0.5 * self.u[i] * tau**2, self.s[i], self.s[i + 1])
        sd = np.maximum(self.sdot[i] + self.u[i] * tau, 0.0)
        return s, sd, self.u[i]

    def sample(self, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration at ``times`` (N,) -> three (N, J) arrays (chain rule on the path)."""
        s, sd, sdd = self.path_time(times)
        q, dq, ddq = self.path.sample(s)
        return q, dq * sd[:, None], ddq * sd[:, None] ** 2 + dq * sdd[:, None]

    def sample_at_rate(self, rate_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(times, q, qd, qdd) at ``rate_hz``, always including t = 0 and t = T."""
        return sample_at_rate(self, rate_hz)

    # -- certified bounds ---------------------------------------------------------------------------
    def interval_polynomials(self) -> np.ndarray:
        """(N, J, 11) coefficients of q on each grid interval in normalised interval time w ∈ [0, 1]."""
        n = self.u.size
        knots = self.path.knots
        seg = np.clip(np.searchsorted(knots, self.s[:-1], side="right") - 1, 0, 2)  # (N,)
        local = np.zeros((3, self.n_joints, 6))
        for k, c in enumerate(self.path.local_coefficients()):
            local[k, :, : c.shape[1]] = c
        dt = np.diff(self.t)
        sigma = np.stack(  # σ(w) = σ0 + a w + b w², local seconds of the segment
            [self.s[:-1] - knots[seg], self.sdot[:-1] * dt, 0.5 * self.u * dt**2], axis=1
        )  # (N, 3)
        powers = np.zeros((n, 6, MAX_DEGREE + 1))  # σ(w)^k, k = 0..5
        powers[:, 0, 0] = 1.0
        for k in range(1, 6):
            prev = powers[:, k - 1]
            powers[:, k] = sigma[:, :1] * prev
            powers[:, k, 1:] += sigma[:, 1:2] * prev[:, :-1]
            powers[:, k, 2:] += sigma[:, 2:3] * prev[:, :-2]
        return np.einsum("njk,nkm->njm", local[seg], powers)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Per joint, upper bounds (J,) of |velocity| and |acceleration| that hold at every instant: the
        Bernstein hulls of the interval polynomials (the true maxima lie within a hair below them)."""
        c = self.interval_polynomials()  # (N, J, 11)
        dt = np.diff(self.t)[:, None, None]
        dv = c[..., 1:] * np.arange(1, MAX_DEGREE + 1)  # d/dw
        da = dv[..., 1:] * np.arange(1, MAX_DEGREE)
        v = np.abs(dv @ _BERN_V.T).max(axis=-1) / dt[..., 0]
        a = np.abs(da @ _BERN_A.T).max(axis=-1) / dt[..., 0] ** 2
        return v.max(axis=0), a.max(axis=0)


def _grid(knots: np.ndarray, intervals: int, min_per_segment: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """Grid points uniform per segment (about ``intervals`` in all, by segment duration) and the knots' indices."""
    durations = np.diff(knots)
    counts = np.maximum(min_per_segment, np.round(intervals * durations / durations.sum())).astype(int)
    pieces = [np.linspace(knots[k], knots[k + 1], counts[k] + 1)[:-1] for k in range(3)]
    grid = np.concatenate([*pieces, knots[-1:]])
    return grid, np.concatenate([[0], np.cumsum(counts)])


def _controllable(A, B, C, ds: float, hi_next: float, x_max: float) -> float:
    """The largest x at a grid point from which some u meets A u + B x <= C and lands x + 2 ds u in
    [0, hi_next]; Fourier-Motzkin on the two-variable LP. 0 is always in the set (rest)."""
    A = np.concatenate([A, [2 * ds, -2 * ds]])
    B = np.concatenate([B, [1.0, -1.0]])
    C = np.concatenate([C, [hi_next, 0.0]])
    eps = 1e-12 * np.abs(A).max()
    up, down, flat = A > eps, A < -eps, np.abs(A) <= eps
    alpha, beta = C / np.where(flat, 1.0, A), -B / np.where(flat, 1.0, A)  # u <= / >= alpha + beta x
    g = (beta[down][:, None] - beta[up][None, :]).ravel()  # lower_k <= upper_m: g x <= h
    h = (alpha[up][None, :] - alpha[down][:, None]).ravel()
    g, h = np.concatenate([g, B[flat]]), np.concatenate([h, C[flat]])
    pos = g > 1e-300
    hi = min(x_max, float((h[pos] / g[pos]).min()) if pos.any() else np.inf)
    return max(hi, 0.0)


def retime(
    path: Trajectory,
    limits: Limits,
    tcp: TcpSpeed | None = None,
    intervals: int = 240,
    margin: float = 0.02,
    end_speed: float | tuple[float | None, float | None] | None = None,
) -> Retimed:
    """The time-optimal time law along ``path`` (planned ``margin`` inside the limits; the certified check of
    ``check_retimed`` then slows it down uniformly in the rare case a bound still exceeds a limit).
    ``end_speed`` (m/s, needs ``tcp``): a lower TCP speed on the first and the last segment, where the fingers
    are among the drugs (lift-off, descent, set-down into the box); a pair (first, last) caps each end on its
    own (None or 0: that end at the full cap)."""
    s, knot_index = _grid(path.knots, intervals)
    n = s.size - 1
    ds = np.diff(s)
    q, dq, ddq = path.sample(s)
    vmax, amax = limits.velocity * (1 - margin), limits.acceleration * (1 - margin)
    with np.errstate(divide="ignore"):
        x_max = np.min((vmax / np.abs(dq)) ** 2, axis=1)
        if tcp is not None:
            cap = np.full(s.size, tcp.cap * (1 - margin))
            first, last = end_speed if isinstance(end_speed, tuple | list) else (end_speed, end_speed)
            grid = np.arange(s.size)
            for speed, end in ((first, grid <= knot_index[1]), (last, grid >= knot_index[2])):
                if speed:
                    cap[end] = np.minimum(cap[end], speed)
            x_max = np.minimum(x_max, (cap / tcp.speed_fn(q, dq)) ** 2)
    x_max[[0, -1]] = 0.0  # at rest at both ends
    # joint acceleration dq u + ddq x within ±amax at both ends of interval i, in the variables (u_i, x_i)
    end_a = dq[1:] + 2 * ds[:, None] * ddq[1:]
    A = np.concatenate([dq[:-1], -dq[:-1], end_a, -end_a], axis=1)  # (N, 4J)
    B = np.concatenate([ddq[:-1], -ddq[:-1], ddq[1:], -ddq[1:]], axis=1)
    C = np.tile(amax, 4)
    hi = np.zeros(n + 1)
    for i in range(n - 1, -1, -1):  # backward: controllable sets [0, hi_i]
        hi[i] = _controllable(A[i], B[i], C, ds[i], hi[i + 1], x_max[i])
    x, u = np.zeros(n + 1), np.zeros(n)
    for i in range(n):  # forward: the largest path acceleration that stays controllable
        Ai, Bi = A[i], B[i]
        rows = Ai > 1e-12 * np.abs(Ai).max()
        top = (hi[i + 1] - x[i]) / (2 * ds[i])
        if rows.any():
            top = min(top, float(((C[rows] - Bi[rows] * x[i]) / Ai[rows]).min()))
        u[i] = top
        x[i + 1] = min(max(x[i] + 2 * ds[i] * u[i], 0.0), hi[i + 1])
        u[i] = (x[i + 1] - x[i]) / (2 * ds[i])
    sdot = np.sqrt(x)
    with np.errstate(divide="ignore"):
        dt = 2 * ds / (sdot[:-1] + sdot[1:])
    if not np.all(np.isfinite(dt)):
        raise PlanningError("retime: the path cannot move (a zero-speed point inside it)")
    return Retimed(path, s, sdot, u, np.concatenate([[0.0], np.cumsum(dt)]), knot_index)


def check_retimed(traj: Retimed, limits: Limits, tcp: TcpSpeed | None = None) -> Feasibility:
    """The limit check of a retimed trajectory: certified velocity / acceleration bounds (``Retimed.bounds``),
    the path's exact joint range (unchanged by retiming), the TCP speed sampled at ``tcp.check_samples``."""
    vmax, amax = traj.bounds()
    lo, hi = position_range(traj.path.coeffs)
    tcp_ratio = None
    if tcp is not None:
        t = np.linspace(0.0, traj.duration, tcp.check_samples)
        q, qd, _ = traj.sample(np.union1d(t, traj.t))
        tcp_ratio = float(tcp.speed_fn(q, qd).max()) / tcp.cap
    return feasibility(vmax, amax, lo.min(axis=0), hi.max(axis=0), limits, tcp, tcp_ratio, noun="bound")


def check_trajectory(traj, limits: Limits, tcp: TcpSpeed | None = None) -> Feasibility:
    """The limit check that fits the trajectory: ``check_retimed`` for a ``Retimed``, else the 3-5-3's exact check."""
    return check_retimed(traj, limits, tcp) if isinstance(traj, Retimed) else check(traj, limits, tcp)


def retime_checked(
    path: Trajectory,
    limits: Limits,
    tcp: TcpSpeed | None = None,
    intervals: int = 240,
    margin: float = 0.02,
    end_speed: float | tuple[float | None, float | None] | None = None,
) -> tuple[Retimed | Trajectory, Feasibility]:
    """``retime`` followed by ``check_retimed``; slowed down uniformly (at most twice) until the check passes.
    A path that does not move (a hold: equal waypoints) is returned as it is, with its own exact check."""
    if np.ptp(path.waypoints, axis=0).max() == 0.0:
        return path, check(path, limits, tcp)
    traj = retime(path, limits, tcp, intervals, margin, end_speed)
    report = check_retimed(traj, limits, tcp)
    for _ in range(2):
        if report.ok or report.scale <= 1.0:
            break
        traj = traj.scaled(report.scale * (1 + 1e-6))
        report = check_retimed(traj, limits, tcp)
    return traj, report
