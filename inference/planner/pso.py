"""Standard particle swarm optimisation of the 3-5-3 segment times (the paper's comparator).

Constant inertia w and c1 = c2 (defaults: Clerc's constriction-equivalent 0.729 / 1.49445). The swarm is
vectorised: each iteration moves all particles with numpy (in place) and evaluates them with one batched
call of ``BatchEvaluator`` (the 14 × 14 system in closed form, one small matmul for all particles and
joints, exact root-based maxima). ``ImprovedPSO`` (ipso.py) overrides the schedule, initialisation and
the chaotic perturbation hook.

Constraint handling (``constraint``):
  - ``penalty``: fitness T + penalty_weight · max(0, k − 1), the constrained problem with an exact
    penalty; an infeasible particle is repaired (scaled up by k) only to be returned;
  - ``repair``: a particle's fitness is the duration after the closed-form time scaling k(t) that makes
    it exactly feasible, T · k (infeasible particles are scaled up, slack ones down), and that scaled
    particle is what is returned.
Position-limit violations (independent of scaling) get fitness +inf in both. Whatever the mode, every
evaluated particle can be repaired by scaling, so the optimiser returns the best repaired particle it
has seen: the result is always feasible, and ``curve[n]`` is the plan length one gets by stopping after
iteration n.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from datasets.errors import ConfigError

from .constraints import BatchEvaluator

CONSTRAINTS = ("repair", "penalty")


@dataclass
class SwarmResult:
    durations: np.ndarray  # (3,) best repaired (feasible) segment times
    total_time: float  # their sum
    curve: np.ndarray  # (N + 1,) best feasible total time after the initial swarm and after each iteration
    wall_s: float
    n_evaluations: int
    positions: np.ndarray | None = None  # (N + 1, M, 3) when recorded
    perturbed: np.ndarray | None = field(default=None)  # (N,) particles perturbed per iteration (IPSO)


class ParticleSwarm:
    """Standard PSO: v ← w v + c1 r1 (pbest − x) + c2 r2 (gbest − x); x ← x + v."""

    name = "pso"

    def __init__(
        self,
        n_particles: int = 30,
        n_iterations: int = 100,
        bounds: tuple[float, float] = (0.05, 5.0),
        velocity_clamp: float = 0.2,
        constraint: str = "penalty",
        penalty_weight: float = 100.0,
        inertia: float = 0.729,
        c1: float = 1.49445,
        c2: float = 1.49445,
        record_positions: bool = False,
    ):
        if n_particles < 2 or n_iterations < 1:
            raise ConfigError(
                f"planner: need n_particles >= 2 and n_iterations >= 1, got {n_particles}, {n_iterations}"
            )
        lo, hi = float(bounds[0]), float(bounds[1])
        if not (0 < lo < hi):
            raise ConfigError(
                f"planner.bounds: need 0 < low < high (seconds per segment), got {list(bounds)}"
            )
        if constraint not in CONSTRAINTS:
            raise ConfigError(f"planner.constraint: {constraint!r} is not one of {CONSTRAINTS}")
        self.n_particles, self.n_iterations = int(n_particles), int(n_iterations)
        self.lo, self.hi = lo, hi
        self.vmax = float(velocity_clamp) * (hi - lo)
        self.constraint, self.penalty_weight = constraint, float(penalty_weight)
        self.inertia, self.c1, self.c2 = float(inertia), float(c1), float(c2)
        self.record_positions = bool(record_positions)

    # -- the parts ImprovedPSO replaces -------------------------------------------------------------
    def coefficients(self, n: int) -> tuple[float, float, float]:
        """(w, c1, c2) at iteration n = 1..N."""
        return self.inertia, self.c1, self.c2

    def initial_positions(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(self.lo, self.hi, size=(self.n_particles, 3))

    def start(self, rng: np.random.Generator) -> None:
        """Per-run state of the subclass hooks."""

    def perturb(self, n, x, v, pbest, pbest_f, gbest, stall, rng) -> int:
        """Hook after the move of iteration n: may overwrite rows of x / v in place; returns how many."""
        return 0

    def _schedule(self) -> list[tuple[float, float, float]]:
        """``coefficients(n)`` for n = 1..N, computed once per optimiser (its settings are fixed)."""
        key = tuple(sorted((k, v) for k, v in vars(self).items() if isinstance(v, (bool, int, float, str))))
        cached = getattr(self, "_schedule_cache", None)
        if cached is None or cached[0] != key:
            cached = (key, [self.coefficients(n) for n in range(1, self.n_iterations + 1)])
            self._schedule_cache = cached
        return cached[1]

    # -- the swarm -----------------------------------------------------------------------------------
    def fitness(self, x: np.ndarray, evaluator: BatchEvaluator) -> tuple[np.ndarray, np.ndarray]:
        """(fitness (M,), repaired feasible total time (M,)) of positions x (M, 3)."""
        k, position_ok = evaluator(x)
        total = x.sum(axis=1)
        if self.constraint == "repair":
            f = repaired = total * k
        else:
            f = total + self.penalty_weight * np.maximum(k - 1.0, 0.0)
            repaired = total * np.maximum(k, 1.0)
        return np.where(position_ok, f, np.inf), np.where(position_ok, repaired, np.inf)

    def optimise(self, evaluator: BatchEvaluator, rng: np.random.Generator) -> SwarmResult:
        t0 = time.perf_counter()
        M, N = self.n_particles, self.n_iterations
        self.start(rng)
        x = self.initial_positions(rng)
        v = rng.uniform(-self.vmax, self.vmax, size=x.shape)
        f, rep = self.fitness(x, evaluator)
        pbest, pbest_f = x.copy(), f.copy()
        g = int(np.argmin(f))
        gbest, gbest_f = x[g].copy(), f[g]
        r = int(np.argmin(rep))
        best_rep, best_rep_x = rep[r], x[r] * (rep[r] / x[r].sum() if np.isfinite(rep[r]) else 1.0)
        stall = np.zeros(M, dtype=int)
        curve = np.empty(N + 1)
        curve[0] = best_rep
        history = np.empty((N + 1, M, 3)) if self.record_positions else None
        if history is not None:
            history[0] = x
        perturbed = np.zeros(N, dtype=int)
        schedule = self._schedule()
        lo, hi, vmax = self.lo, self.hi, self.vmax
        social, out = np.empty_like(x), np.empty(x.shape, dtype=bool)
        x = x.copy()  # moved in place from here on
        for n in range(1, N + 1):
            w, c1, c2 = schedule[n - 1]
            r1, r2 = rng.random((2, M, 3))
            # v = w v + c1 r1 (pbest − x) + c2 r2 (gbest − x), in place, in the same order of operations
            v *= w
            r1 *= c1
            r1 *= np.subtract(pbest, x, out=social)
            v += r1
            r2 *= c2
            r2 *= np.subtract(gbest, x, out=social)
            v += r2
            np.maximum(np.minimum(v, vmax, out=v), -vmax, out=v)
            x += v
            np.logical_or(np.less(x, lo, out=out), x > hi, out=out)
            np.copyto(v, 0.0, where=out)
            np.maximum(np.minimum(x, hi, out=x), lo, out=x)
            perturbed[n - 1] = self.perturb(n, x, v, pbest, pbest_f, gbest, stall, rng)
            f, rep = self.fitness(x, evaluator)
            better = f < pbest_f
            improved = better & (f < pbest_f - 1e-9 * np.where(np.isfinite(pbest_f), pbest_f, 0.0))
            stall = np.where(improved, 0, stall + 1)
            np.copyto(pbest, x, where=better[:, None])
            np.copyto(pbest_f, f, where=better)
            g = int(np.argmin(pbest_f))
            if pbest_f[g] < gbest_f:
                gbest, gbest_f = pbest[g].copy(), pbest_f[g]
            r = int(np.argmin(rep))
            if rep[r] < best_rep:
                best_rep, best_rep_x = rep[r], x[r] * (rep[r] / x[r].sum())
            curve[n] = best_rep
            if history is not None:
                history[n] = x
        if not np.isfinite(best_rep):
            raise ValueError(
                "planner: no particle met the joint position limits (the quintic overshoots them for every "
                "tried ratio t1:t2:t3); move the waypoints away from the limits or widen planner.bounds"
            )
        return SwarmResult(
            durations=np.asarray(best_rep_x, dtype=float),
            total_time=float(best_rep_x.sum()),
            curve=curve,
            wall_s=time.perf_counter() - t0,
            n_evaluations=M * (N + 1),
            positions=history,
            perturbed=perturbed,
        )
