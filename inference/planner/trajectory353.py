"""The 3-5-3 piecewise-polynomial joint trajectory (paper, "Framework for robotic arm trajectory planning").

Per joint, a cubic h1, a quintic h2 and a cubic h3, each in its local time τ ∈ [0, t_i], pass through
the four points θ0 (start), θ1 (lift-off), θ2 (set-down), θ3 (goal) with zero velocity and
acceleration at start and goal and position, velocity and acceleration continuous at θ1 and θ2:
14 unknowns per joint. The 14 × 14 matrix depends only on (t1, t2, t3), so one batched
``np.linalg.solve`` with a (14, n_joints) right-hand side serves all joints of all particles
(``solve_coefficients``). Solved by elimination the system has a closed form
(``closed_form_coefficients``, used by trajectories and the optimisers' evaluator; the tests check
it against the solve): the cubics are fixed by the waypoints and the quintic is a Hermite quintic
whose coefficients are linear in (1, t2/t1, (t2/t1)², t2/t3, (t2/t3)²).

Coefficients are stored per segment in normalised time s = τ / t_i (c_k = a_k t_i^k). In s the
shape of the path does not change when all durations are multiplied by k; velocity scales by 1/k
and acceleration by 1/k², which is what the closed-form time scaling uses.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import numpy as np

from .polyroots import derivative, horner, max_abs_on_unit, range_on_unit

N_UNKNOWNS = 14
_OFFSETS = (0, 4, 10)  # first unknown of h1, h2, h3
_DEGREES = (3, 5, 3)


# The 14 equations of REFERENCE.md, one per row: (segment, order of derivative, at "start"/"end", sign).
# Junction rows hold two terms: h_i^(order)(t_i) - h_{i+1}^(order)(0) = 0.
_EQUATIONS = (
    ((0, 0, "start", 1),),  # h1(0) = θ0
    ((0, 1, "start", 1),),  # h1'(0) = 0
    ((0, 2, "start", 1),),  # h1''(0) = 0
    ((0, 0, "end", 1),),  # h1(t1) = θ1
    ((1, 0, "start", 1),),  # h2(0) = θ1
    ((0, 1, "end", 1), (1, 1, "start", -1)),  # h1'(t1) = h2'(0)
    ((0, 2, "end", 1), (1, 2, "start", -1)),  # h1''(t1) = h2''(0)
    ((1, 0, "end", 1),),  # h2(t2) = θ2
    ((2, 0, "start", 1),),  # h3(0) = θ2
    ((1, 1, "end", 1), (2, 1, "start", -1)),  # h2'(t2) = h3'(0)
    ((1, 2, "end", 1), (2, 2, "start", -1)),  # h2''(t2) = h3''(0)
    ((2, 0, "end", 1),),  # h3(t3) = θ3
    ((2, 1, "end", 1),),  # h3'(t3) = 0
    ((2, 2, "end", 1),),  # h3''(t3) = 0
)


def _template() -> tuple[np.ndarray, ...]:
    """Every non-zero matrix entry as coef · t_seg**power: (flat index, segment, power, coef) arrays."""
    flat, seg_of, power_of, coef_of = [], [], [], []
    for row, terms in enumerate(_EQUATIONS):
        for seg, order, where, sign in terms:
            for k in range(order, _DEGREES[seg] + 1):
                power = k - order
                if where == "start" and power > 0:
                    continue  # τ = 0 kills every term but τ**0
                flat.append(row * N_UNKNOWNS + _OFFSETS[seg] + k)
                seg_of.append(seg)
                power_of.append(power)
                coef_of.append(sign * np.prod(np.arange(k - order + 1, k + 1), dtype=float))
    return np.array(flat), np.array(seg_of), np.array(power_of), np.array(coef_of)


_FLAT, _SEG, _POW, _COEF = _template()
# segment and power of each unknown, for the change to normalised time (c_k = a_k t^k)
_UNKNOWN_SEG = np.repeat(np.arange(3), [d + 1 for d in _DEGREES])
_UNKNOWN_POW = np.concatenate([np.arange(d + 1) for d in _DEGREES])


def duration_powers(durations: np.ndarray) -> np.ndarray:
    """t_i**k for k = 0..5 -> (P, 3, 6), by repeated multiplication (``**`` is slow on small arrays)."""
    t = np.atleast_2d(durations)
    pw = np.empty(t.shape + (6,))
    pw[..., 0] = 1.0
    for k in range(1, 6):
        pw[..., k] = pw[..., k - 1] * t
    return pw


def build_system(durations: np.ndarray, powers: np.ndarray | None = None) -> np.ndarray:
    """The 14 × 14 matrices for durations (P, 3) -> (P, 14, 14); row r is equation r of ``_EQUATIONS``."""
    pw = duration_powers(np.asarray(durations, dtype=float)) if powers is None else powers
    A = np.zeros((pw.shape[0], N_UNKNOWNS * N_UNKNOWNS))
    A[:, _FLAT] = _COEF * pw[:, _SEG, _POW]
    return A.reshape(-1, N_UNKNOWNS, N_UNKNOWNS)


def build_rhs(waypoints: np.ndarray) -> np.ndarray:
    """Right-hand side (14, J) for waypoints (4, J)."""
    q = np.asarray(waypoints, dtype=float)
    b = np.zeros((N_UNKNOWNS, q.shape[1]))
    b[0], b[3], b[4], b[7], b[8], b[11] = q[0], q[1], q[1], q[2], q[2], q[3]
    return b


def solve_normalised(durations: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """One batched solve of (P, 14, 14) against the shared (14, J) right-hand side, returned in
    normalised time: (P, 14, J), unknown u scaled by t_seg(u)**power(u)."""
    t = np.atleast_2d(np.asarray(durations, dtype=float))
    pw = duration_powers(t)
    x = np.linalg.solve(build_system(t, pw), np.broadcast_to(rhs, (t.shape[0],) + rhs.shape))
    return x * pw[:, _UNKNOWN_SEG, _UNKNOWN_POW][:, :, None]


def unpack(normalised: np.ndarray) -> np.ndarray:
    """(P, 14, J) -> (P, 3, J, 6) per-segment coefficients, cubics zero-padded."""
    P, _, J = normalised.shape
    c = np.zeros((P, 3, J, 6))
    for seg, (off, deg) in enumerate(zip(_OFFSETS, _DEGREES)):
        c[:, seg, :, : deg + 1] = np.swapaxes(normalised[:, off : off + deg + 1, :], 1, 2)
    return c


def solve_coefficients(durations: np.ndarray, waypoints: np.ndarray) -> np.ndarray:
    """Normalised-time coefficients (P, 3, J, 6) (ascending powers of s, cubics zero-padded), by the
    batched 14 × 14 solve. ``closed_form_coefficients`` gives the same without a solve."""
    return unpack(solve_normalised(durations, build_rhs(waypoints)))


# The 14 × 14 system solved by elimination. h1 has three conditions at τ = 0 (θ0, zero velocity and
# acceleration), so h1 = θ0 + d1 s³ with d1 = θ1 − θ0; likewise h3 = θ3 + d3 (s − 1)³ with d3 = θ3 − θ2.
# Continuity then fixes the quintic's end values in its normalised time, with r1 = t2 / t1, r3 = t2 / t3:
#   p(0) = θ1, p'(0) = 3 d1 r1, p''(0) = 6 d1 r1²,  p(1) = θ2, p'(1) = 3 d3 r3, p''(1) = −6 d3 r3²,
# a quintic Hermite problem with the closed form below (D = θ2 − θ1). Every quintic coefficient is
# linear in the features (1, r1, r1², r3, r3²): rows of QUINTIC_FEATURES, columns (D, d1, d3).
QUINTIC_FEATURES = np.array(
    [  # k0 (θ1 added separately), k1 .. k5; each entry: ((coef of D), (r1, r1² coefs of d1), (r3, r3² of d3))
        [[0, 0, 0], [0, 0, 0], [0, 0, 0]],
        [[0, 0, 0], [3, 0, 0], [0, 0, 0]],
        [[0, 0, 0], [0, 3, 0], [0, 0, 0]],
        [[10, 0, 0], [-18, -9, 0], [-12, -3, 0]],
        [[-15, 0, 0], [24, 9, 0], [21, 6, 0]],
        [[6, 0, 0], [-9, -3, 0], [-9, -3, 0]],
    ],
    dtype=float,
)


def quintic_weights(waypoints: np.ndarray) -> np.ndarray:
    """(5, 6, J) weights W with quintic coefficients k[p, i, j] = sum_f feature[p, f] W[f, i, j] + θ1[j] [i = 0],
    features (1, r1, r1², r3, r3²)."""
    q = np.asarray(waypoints, dtype=float)
    D, d1, d3 = q[2] - q[1], q[1] - q[0], q[3] - q[2]
    F = QUINTIC_FEATURES
    W = np.empty((5, 6, q.shape[1]))
    W[0] = F[:, 0, 0, None] * D
    W[1] = F[:, 1, 0, None] * d1
    W[2] = F[:, 1, 1, None] * d1
    W[3] = F[:, 2, 0, None] * d3
    W[4] = F[:, 2, 1, None] * d3
    return W


def closed_form_coefficients(durations: np.ndarray, waypoints: np.ndarray) -> np.ndarray:
    """Normalised-time coefficients (P, 3, J, 6) in closed form (the elimination above); equal to
    ``solve_coefficients`` up to rounding, without the solve."""
    t = np.atleast_2d(np.asarray(durations, dtype=float))
    q = np.asarray(waypoints, dtype=float)
    r1, r3 = t[:, 1] / t[:, 0], t[:, 1] / t[:, 2]
    feats = np.stack([np.ones_like(r1), r1, r1 * r1, r3, r3 * r3], axis=1)  # (P, 5)
    c = np.zeros((t.shape[0], 3, q.shape[1], 6))
    c[:, 0, :, 0], c[:, 0, :, 3] = q[0], q[1] - q[0]  # h1 = θ0 + d1 s³
    d3 = q[3] - q[2]  # h3 = θ3 + d3 (s − 1)³ = (θ3 − d3) + 3 d3 s − 3 d3 s² + d3 s³
    c[:, 2, :, 0], c[:, 2, :, 1], c[:, 2, :, 2], c[:, 2, :, 3] = q[3] - d3, 3 * d3, -3 * d3, d3
    c[:, 1] = np.swapaxes(np.tensordot(feats, quintic_weights(q), axes=(1, 0)), 1, 2)  # (P, J, 6)
    c[:, 1, :, 0] += q[1]
    return c


def shape_extrema(coeffs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact max |dp/ds| and max |d²p/ds²| per segment and joint, (..., 3, J) each.

    Divide by t_i and t_i² for the physical velocity and acceleration maxima.
    """
    d1 = derivative(coeffs)  # degree <= 4
    return max_abs_on_unit(d1), max_abs_on_unit(derivative(d1))


def position_range(coeffs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact (min, max) position per segment and joint, (..., 3, J) each (from the roots of the velocity)."""
    return range_on_unit(coeffs)


def _bernstein_matrix(n: int = 5) -> np.ndarray:
    M = np.zeros((n + 1, n + 1))
    for i in range(n + 1):
        for k in range(i + 1):
            M[i, k] = comb(i, k) / comb(n, k)
    return M


_BERNSTEIN = _bernstein_matrix()


def position_hull(coeffs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cheap conservative (min, max) position bounds from the Bernstein coefficients (convex-hull property)."""
    b = coeffs @ _BERNSTEIN.T
    return b.min(axis=-1), b.max(axis=-1)


@dataclass(frozen=True)
class Trajectory:
    """A 3-5-3 joint trajectory that can be sampled at any time or rate.

    durations: (3,) segment times t1, t2, t3 in s; coeffs: (3, J, 6) in normalised time per segment.
    """

    durations: np.ndarray
    coeffs: np.ndarray
    waypoints: np.ndarray

    @classmethod
    def from_durations(cls, durations, waypoints) -> Trajectory:
        t = np.asarray(durations, dtype=float).reshape(3)
        q = np.asarray(waypoints, dtype=float)
        return cls(durations=t, coeffs=closed_form_coefficients(t[None], q)[0], waypoints=q)

    @property
    def duration(self) -> float:
        return float(self.durations.sum())

    @property
    def n_joints(self) -> int:
        return int(self.coeffs.shape[1])

    @property
    def knots(self) -> np.ndarray:
        """Segment start/end times (4,): 0, t1, t1+t2, T."""
        return np.concatenate([[0.0], np.cumsum(self.durations)])

    def scaled(self, k: float) -> Trajectory:
        """The same path with every duration multiplied by k (velocity / k, acceleration / k²)."""
        return Trajectory(durations=self.durations * float(k), coeffs=self.coeffs, waypoints=self.waypoints)

    def local_coefficients(self) -> list[np.ndarray]:
        """Per segment, (J, deg+1) coefficients a_k of the polynomial in local time τ (seconds)."""
        out = []
        for seg, deg in enumerate(_DEGREES):
            powers = self.durations[seg] ** np.arange(deg + 1)
            out.append(self.coeffs[seg, :, : deg + 1] / powers)
        return out

    def sample(self, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration at ``times`` (N,) -> three (N, J) arrays.

        Times outside [0, T] hold the end point (zero velocity and acceleration there by construction).
        """
        t = np.clip(np.asarray(times, dtype=float).reshape(-1), 0.0, self.duration)
        knots = self.knots
        seg = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, 2)  # (N,)
        dur = self.durations[seg]
        s = np.clip((t - knots[seg]) / dur, 0.0, 1.0)
        c = self.coeffs[seg]  # (N, J, 6)
        d1 = derivative(c)
        d2 = derivative(d1)
        s_ = s[:, None, None]
        q = horner(c, s_)[..., 0]
        qd = horner(d1, s_)[..., 0] / dur[:, None]
        qdd = horner(d2, s_)[..., 0] / dur[:, None] ** 2
        return q, qd, qdd

    def sample_at_rate(self, rate_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(times, q, qd, qdd) at ``rate_hz``, always including t = 0 and t = T."""
        return sample_at_rate(self, rate_hz)

    def maxima(self) -> tuple[np.ndarray, np.ndarray]:
        """Exact per-joint max |velocity| and |acceleration| over the whole trajectory, (J,) each."""
        dv, da = shape_extrema(self.coeffs)  # (3, J)
        t = self.durations[:, None]
        return (dv / t).max(axis=0), (da / t**2).max(axis=0)


def sample_at_rate(traj, rate_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(times, q, qd, qdd) of any trajectory (``duration``, ``sample``) at ``rate_hz``, t = 0 and t = T included."""
    if not rate_hz > 0:
        raise ValueError(f"rate_hz must be > 0, got {rate_hz}")
    n = int(np.ceil(traj.duration * rate_hz)) + 1
    times = np.linspace(0.0, traj.duration, max(n, 2))
    return (times, *traj.sample(times))


def _piece_bernstein_matrix(pieces: int, n: int = 5) -> np.ndarray:
    """(pieces · (n+1), n+1): power coefficients on [0, 1] -> Bernstein coefficients on each of
    ``pieces`` equal sub-intervals (p(a + h u) re-expanded in u, then ``_BERNSTEIN``)."""
    h = 1.0 / pieces
    out = []
    for i in range(pieces):
        a = i * h
        T = np.zeros((n + 1, n + 1))  # T[m, k]: coefficient of u^m contributed by c_k
        for k in range(n + 1):
            for m in range(k + 1):
                T[m, k] = comb(k, m) * a ** (k - m) * h**m
        out.append(_bernstein_matrix(n) @ T)
    return np.concatenate(out, axis=0)


HULL_PIECES = 16
_PIECE_BERNSTEIN = _piece_bernstein_matrix(HULL_PIECES)


def piecewise_position_hull(coeffs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Range bounds of quintics (..., 6) from the Bernstein hulls of ``HULL_PIECES`` sub-intervals:
    (outer min, outer max) contain the range (convex hull per piece) and (inner min, inner max) are
    attained (the pieces' end values are values of p), so the exact range lies between the two."""
    b = (coeffs @ _PIECE_BERNSTEIN.T).reshape(coeffs.shape[:-1] + (HULL_PIECES, 6))
    ends = b[..., [0, -1]]
    return b.min(axis=(-2, -1)), b.max(axis=(-2, -1)), ends.min(axis=(-2, -1)), ends.max(axis=(-2, -1))
