"""The exact optimum T* of the 3-5-3 segment times: closed-form scale plus a 2-D search over ratios.

Multiplying every duration by k divides velocity by k and acceleration by k², so for any ratio
t1 : t2 : t3 the smallest feasible scale k(t) (``BatchEvaluator``) is closed-form and the shortest
feasible total time with that ratio is F(t) = (t1 + t2 + t3) · k(t), invariant along rays. The
optimum is therefore a 2-D problem: we parameterise the ratio by y = (ln t1/t2, ln t3/t2), evaluate a
coarse grid over [−R, R]² in one batch, then refine the best few cells with shrinking local grids
(one batched evaluation per round for all candidates; after ``candidate_rounds`` only the leading
basin is kept) until the step is below ``tolerance``. Where two limits bind at once the optimum lies
in a narrow curved valley that a grid search leaves early (errors up to ~4e-6 in T measured), so a
batched evolution strategy with covariance adaptation then polishes the point (``polish``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from math import sqrt

import numpy as np

from datasets.errors import ConfigError

from .constraints import BatchEvaluator


@dataclass
class ExactResult:
    durations: np.ndarray  # (3,) feasible, optimal segment times
    total_time: float  # T*
    wall_s: float
    n_evaluations: int
    rounds: int


def _durations(y: np.ndarray) -> np.ndarray:
    """Log-ratios (n, 2) -> duration triples (n, 3) with t2 = 1."""
    t = np.ones((y.shape[0], 3))
    t[:, 0], t[:, 2] = np.exp(y[:, 0]), np.exp(y[:, 1])
    return t


class ExactOptimum:
    name = "exact"

    def __init__(
        self,
        log_ratio_range: float = 3.0,
        coarse_points: int = 16,
        local_points: int = 7,
        shrink: float = 3.0,
        candidates: int = 2,
        candidate_rounds: int = 2,
        tolerance: float = 1e-3,
        max_rounds: int = 60,
        polish: bool = True,
        polish_samples: int = 24,
        polish_generations: int = 60,
        polish_tolerance: float = 1e-5,
        seed: int = 0,
    ):
        if log_ratio_range <= 0 or coarse_points < 3 or local_points < 3 or local_points % 2 == 0:
            raise ConfigError(
                "planner: need log_ratio_range > 0, coarse_points >= 3 and odd local_points >= 3"
            )
        if not 1.0 < shrink < local_points:
            raise ConfigError(f"planner.shrink must lie in (1, local_points), got {shrink}")
        self.R, self.coarse, self.local = float(log_ratio_range), int(coarse_points), int(local_points)
        self.shrink, self.candidates, self.candidate_rounds = (
            float(shrink),
            int(candidates),
            int(candidate_rounds),
        )
        self.tolerance, self.max_rounds = float(tolerance), int(max_rounds)
        self.polish, self.polish_samples, self.polish_generations = (
            bool(polish),
            int(polish_samples),
            int(polish_generations),
        )
        self.seed, self.polish_tolerance = int(seed), float(polish_tolerance)
        h = self.local // 2
        g = np.arange(-h, h + 1, dtype=float)
        self._offsets = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)  # (L², 2) in steps
        self._edge = np.abs(self._offsets).max(axis=1) == h

    def objective(self, y: np.ndarray, evaluator: BatchEvaluator) -> np.ndarray:
        """F(y): the shortest feasible total time for each log-ratio pair, +inf off the position limits."""
        t = _durations(y)
        k, position_ok = evaluator(t)
        return np.where(position_ok, t.sum(axis=1) * k, np.inf)

    def optimise(self, evaluator: BatchEvaluator, rng: np.random.Generator | None = None) -> ExactResult:
        t0 = time.perf_counter()
        axis = np.linspace(-self.R, self.R, self.coarse)
        grid = np.stack(np.meshgrid(axis, axis, indexing="ij"), axis=-1).reshape(-1, 2)
        f = self.objective(grid, evaluator)
        n_eval = grid.shape[0]
        if not np.isfinite(f).any():
            raise ValueError(
                "planner: every ratio t1:t2:t3 on the search grid leaves the joint position limits; "
                "move the waypoints away from the limits"
            )
        chosen = self._distinct_minima(grid, f, axis[1] - axis[0])
        centres, best_f = grid[chosen], f[chosen]  # their objective values are the grid's
        steps = np.full(len(centres), (axis[1] - axis[0]) / 2.0)
        rounds = 0
        while rounds < self.max_rounds and steps.max() > self.tolerance:
            # the local grid turns by the golden angle each round: an optimum in a narrow diagonal valley
            # (two limits active at once) is then not missed by an axis-aligned pattern
            a = rounds * 2.399963229728653
            rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
            pts = centres[:, None, :] + steps[:, None, None] * (self._offsets @ rot.T)[None]  # (C, L², 2)
            pts = np.clip(pts, -self.R, self.R)  # the ratio box: t1/t2 and t3/t2 within e^±R
            vals = self.objective(pts.reshape(-1, 2), evaluator).reshape(pts.shape[:2])
            n_eval += vals.size
            i = np.argmin(vals, axis=1)
            improved = vals[np.arange(len(i)), i] < best_f
            centres = np.where(improved[:, None], pts[np.arange(len(i)), i], centres)
            best_f = np.where(improved, vals[np.arange(len(i)), i], best_f)
            on_edge = improved & self._edge[i]
            steps = np.where(
                on_edge, steps, np.where(improved, steps / np.sqrt(self.shrink), steps / self.shrink)
            )
            rounds += 1
            if rounds == self.candidate_rounds and len(centres) > 1:  # keep only the leading basin
                c = int(np.argmin(best_f))
                centres, steps, best_f = centres[c : c + 1], steps[c : c + 1], best_f[c : c + 1]
        c = int(np.argmin(best_f))
        centre, f_centre = centres[c], best_f[c]
        if self.polish:
            centre, f_centre, n_polish, g = self._polish(centre, f_centre, evaluator, max(steps[c], 1e-4))
            n_eval += n_polish
            rounds += g
        t = _durations(centre[None])
        durations = t[0] * (f_centre / t[0].sum())  # F = (t1 + t2 + t3) · k: the scale without a call
        return ExactResult(durations, float(durations.sum()), time.perf_counter() - t0, n_eval, rounds)

    def _polish(self, centre, f_centre, evaluator, sigma):
        """Elitist evolution strategy with a rank-μ covariance update, batched per generation.

        Where two limits bind at once the optimum sits at the bottom of a narrow curved valley that
        a grid pattern search crawls along only slowly; the covariance learns the valley direction.
        The 2 × 2 covariance algebra (Cholesky factor, determinant, largest eigenvalue) is done in
        closed form on Python floats: per generation only the sampling and one batched evaluation
        touch numpy.
        """
        rng = np.random.default_rng(self.seed)
        lam, mu = self.polish_samples, max(2, self.polish_samples // 4)
        w = np.log(mu + 0.5) - np.log(np.arange(1, mu + 1))
        w /= w.sum()
        ca, cb, cc = 1.0, 0.0, 1.0  # C = [[ca, cb], [cb, cc]]
        n_eval = 0
        A = np.zeros((2, 2))
        for g in range(1, self.polish_generations + 1):  # noqa: B007 (g is returned)
            l11 = sqrt(ca)
            l21 = cb / l11
            A[0, 0], A[1, 0], A[1, 1] = l11, l21, sqrt(max(cc - l21 * l21, 0.0))
            z = rng.standard_normal((lam, 2)) @ A.T
            y = np.maximum(np.minimum(centre + sigma * z, self.R), -self.R)  # the grid's ratio box
            f = self.objective(y, evaluator)
            n_eval += lam
            order = np.argsort(f)
            zb = z[order[:mu]]
            S = (zb * w[:, None]).T @ zb  # Σ w_i z_i z_iᵀ over the μ best
            ca, cb, cc = 0.7 * ca + 0.3 * S[0, 0], 0.7 * cb + 0.3 * S[0, 1], 0.7 * cc + 0.3 * S[1, 1]
            norm = sqrt(max(ca * cc - cb * cb, 1e-300))  # keep the volume (det C = 1): σ carries the scale
            ca, cb, cc = ca / norm, cb / norm, cc / norm
            best = order[0]
            if f[best] < f_centre:
                centre, f_centre = y[best], f[best]
                sigma *= 1.3
            else:
                sigma *= 0.6
            largest = 0.5 * (ca + cc) + sqrt(0.25 * (ca - cc) ** 2 + cb * cb)
            if sigma * sqrt(largest) < self.polish_tolerance:
                break
        return centre, f_centre, n_eval, g

    def _distinct_minima(self, grid: np.ndarray, f: np.ndarray, spacing: float) -> list[int]:
        """Indices of the best grid points, at most ``candidates``, at least two cells apart (distinct basins)."""
        order = np.argsort(f)
        chosen = []
        for i in order:
            if not np.isfinite(f[i]):
                break
            if all(np.abs(grid[i] - grid[j]).max() > 2.5 * spacing for j in chosen):
                chosen.append(i)
            if len(chosen) == self.candidates:
                break
        return chosen
