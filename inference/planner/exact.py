"""The exact optimum T* of the 3-5-3 segment times: closed-form scale plus a 2-D search over ratios.

Multiplying every duration by k divides velocity by k and acceleration by k², so for any ratio
t1 : t2 : t3 the smallest feasible scale k(t) (``BatchEvaluator``) is closed-form and the shortest
feasible total time with that ratio is F(t) = (t1 + t2 + t3) · k(t), invariant along rays. The
optimum is therefore a 2-D problem: we parameterise the ratio by y = (ln t1/t2, ln t3/t2), evaluate a
coarse grid over [−R, R]² in one batch, then refine the best few cells with shrinking local grids
(one batched evaluation per round for all candidates; after ``candidate_rounds`` only the leading
basin is kept) until the step is below ``tolerance`` (in log-ratio; T is then exact to about 1e-7).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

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
        tolerance: float = 1e-6,
        max_rounds: int = 60,
    ):
        if log_ratio_range <= 0 or coarse_points < 3 or local_points < 3 or local_points % 2 == 0:
            raise ConfigError("planner: need log_ratio_range > 0, coarse_points >= 3 and odd local_points >= 3")
        if not 1.0 < shrink < local_points:
            raise ConfigError(f"planner.shrink must lie in (1, local_points), got {shrink}")
        self.R, self.coarse, self.local = float(log_ratio_range), int(coarse_points), int(local_points)
        self.shrink, self.candidates, self.candidate_rounds = float(shrink), int(candidates), int(candidate_rounds)
        self.tolerance, self.max_rounds = float(tolerance), int(max_rounds)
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
        centres = self._distinct_minima(grid, f, axis[1] - axis[0])
        steps = np.full(len(centres), (axis[1] - axis[0]) / 2.0)
        best_f = self.objective(centres, evaluator)
        rounds = 0
        while rounds < self.max_rounds and steps.max() > self.tolerance:
            pts = centres[:, None, :] + steps[:, None, None] * self._offsets[None]  # (C, L², 2)
            vals = self.objective(pts.reshape(-1, 2), evaluator).reshape(pts.shape[:2])
            n_eval += vals.size
            i = np.argmin(vals, axis=1)
            improved = vals[np.arange(len(i)), i] < best_f
            centres = np.where(improved[:, None], pts[np.arange(len(i)), i], centres)
            best_f = np.where(improved, vals[np.arange(len(i)), i], best_f)
            on_edge = improved & self._edge[i]
            steps = np.where(on_edge, steps, steps / self.shrink)  # keep the step while walking
            rounds += 1
            if rounds == self.candidate_rounds and len(centres) > 1:  # keep only the leading basin
                c = int(np.argmin(best_f))
                centres, steps, best_f = centres[c : c + 1], steps[c : c + 1], best_f[c : c + 1]
        c = int(np.argmin(best_f))
        t = _durations(centres[c : c + 1])
        k, _ = evaluator(t)
        durations = t[0] * k[0]
        return ExactResult(durations, float(durations.sum()), time.perf_counter() - t0, n_eval + 2, rounds)

    def _distinct_minima(self, grid: np.ndarray, f: np.ndarray, spacing: float) -> np.ndarray:
        """The best grid points, at most ``candidates``, at least two cells apart (distinct basins)."""
        order = np.argsort(f)
        chosen = []
        for i in order:
            if not np.isfinite(f[i]):
                break
            if all(np.abs(grid[i] - grid[j]).max() > 2.5 * spacing for j in chosen):
                chosen.append(i)
            if len(chosen) == self.candidates:
                break
        return grid[chosen]
