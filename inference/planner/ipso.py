"""The paper's improved PSO (IPSO) for the 3-5-3 segment times, every part of it.

1. Nonlinear decreasing inertia (paper Eq. for ω):
       ω(n) = ω_min + (ω_max − ω_min)/2 · [1 + cos((n − 1) π / (N − 1))],  ω_max = 0.86, ω_min = 0.44.
2. Dynamic learning factors (paper Eqs. for c1, c2):
       c1(n) = c11 + sin(π/2 · (1 − n/N)),  c2(n) = c21 − sin(π/2 · (1 − n/N)),  c11 = c21 = 1.3.
3. Logistic chaotic initialisation through the carrier transform (paper Eq. for x_tj):
       ch_{i+1} = μ ch_i (1 − ch_i) (μ = 4, one sequence per dimension over the m particles),
       x = x_max − (x_max − x_min) · ch.
4. Tent-map chaotic perturbation of prematurely converged particles (paper Eqs. for ψ⁺ and I**), φ = 0.6:
       th ← th / φ if th < φ else (1 − th) / (1 − φ),
       ψ⁺ = (1 − α) · P̂_d + α · th,     I** = ψ⁺ · (x_max − x_min) + x_min,
   where P̂_d is the global best P_d normalised to [0, 1].

Open details the paper leaves, decided here (all configurable):
  - ψ⁺: the printed (P_d − α·th)/(1 − α) leaves [0, 1] for most values (P̂ = 0.2, α = 0.3, th = 0.9 gives
    −0.10) although I** maps ψ⁺ back through the carrier as if it were in [0, 1]; we use the convex
    combination above, which stays in [0, 1] and moves the particle a fraction α from P_d towards th.
  - "Prematurely converged": a particle whose personal best has not improved (relative 1e-9) for
    ``stall_iterations`` = 5 consecutive iterations.
  - How many: at most ``perturb_fraction`` = 20 % of the swarm per iteration (6 of 30), the stalled
    ones with the worst personal best first; their velocity is reset to zero and the stall count cleared.
  - α: decays geometrically from ``alpha_start`` = 0.2 to ``alpha_end`` = 0.002 over the run, so the
    chaotic search is global early and a fine local search around P_d late.
  - The tent state is kept per particle and dimension, seeded from the run's generator, and reseeded
    if it reaches the map's degenerate points 0 or 1.
The perturbed positions replace the PSO move of that iteration, so each iteration still evaluates the
swarm with one batched solve.
"""

from __future__ import annotations

import numpy as np

from datasets.errors import ConfigError

from .pso import ParticleSwarm


def logistic_sequence(n: int, dims: int, rng: np.random.Generator, mu: float = 4.0) -> np.ndarray:
    """(n, dims) logistic-map values in (0, 1), one chaotic sequence per dimension."""
    ch = np.empty((n, dims))
    x = rng.uniform(0.05, 0.95, size=dims)
    fixed = np.array([0.0, 0.25, 0.5, 0.75, 1.0])  # fixed points / pre-images of 0 for μ = 4
    while np.any(np.min(np.abs(x[:, None] - fixed), axis=1) < 1e-3):
        x = rng.uniform(0.05, 0.95, size=dims)
    for i in range(n):
        ch[i] = x
        x = mu * x * (1.0 - x)
    return ch


def tent_step(th: np.ndarray, phi: float) -> np.ndarray:
    """One step of the skew tent map with peak at φ."""
    return np.where(th < phi, th / phi, (1.0 - th) / (1.0 - phi))


class ImprovedPSO(ParticleSwarm):
    name = "ipso"

    def __init__(
        self,
        *,
        w_max: float = 0.86,
        w_min: float = 0.44,
        c11: float = 1.3,
        c21: float = 1.3,
        chaotic_init: bool = True,
        logistic_mu: float = 4.0,
        perturbation: bool = True,
        tent_phi: float = 0.6,
        stall_iterations: int = 5,
        perturb_fraction: float = 0.2,
        alpha_start: float = 0.2,
        alpha_end: float = 0.002,
        nonlinear_inertia: bool = True,
        dynamic_learning: bool = True,
        **swarm,
    ):
        super().__init__(**swarm)
        if not 0 < tent_phi < 1:
            raise ConfigError(f"planner.tent_phi must lie in (0, 1), got {tent_phi}")
        if not (0 < alpha_end <= alpha_start < 1):
            raise ConfigError(
                f"planner: need 0 < alpha_end <= alpha_start < 1, got {alpha_end}, {alpha_start}"
            )
        self.w_max, self.w_min, self.c11, self.c21 = float(w_max), float(w_min), float(c11), float(c21)
        self.chaotic_init, self.logistic_mu = bool(chaotic_init), float(logistic_mu)
        self.perturbation, self.tent_phi = bool(perturbation), float(tent_phi)
        self.stall_iterations, self.perturb_fraction = int(stall_iterations), float(perturb_fraction)
        self.alpha_start, self.alpha_end = float(alpha_start), float(alpha_end)
        self.nonlinear_inertia, self.dynamic_learning = bool(nonlinear_inertia), bool(dynamic_learning)
        self._tent = None

    def coefficients(self, n: int) -> tuple[float, float, float]:
        N = self.n_iterations
        if self.nonlinear_inertia:
            w = self.w_min + 0.5 * (self.w_max - self.w_min) * (1.0 + np.cos((n - 1) * np.pi / max(N - 1, 1)))
        else:
            w = self.inertia
        if self.dynamic_learning:
            s = np.sin(0.5 * np.pi * (1.0 - n / N))
            return float(w), self.c11 + s, self.c21 - s
        return float(w), self.c1, self.c2

    def initial_positions(self, rng: np.random.Generator) -> np.ndarray:
        if not self.chaotic_init:
            return super().initial_positions(rng)
        ch = logistic_sequence(self.n_particles, 3, rng, self.logistic_mu)
        return self.hi - (self.hi - self.lo) * ch  # the carrier transform

    def start(self, rng: np.random.Generator) -> None:
        self._tent = rng.uniform(0.01, 0.99, size=(self.n_particles, 3))
        steps = np.arange(self.n_iterations) / max(self.n_iterations - 1, 1)
        self._alpha = self.alpha_start * (self.alpha_end / self.alpha_start) ** steps  # α at n = 1..N
        self._limit = max(1, int(round(self.perturb_fraction * self.n_particles)))

    def perturb(self, n, x, v, pbest, pbest_f, gbest, stall, rng) -> int:
        if not self.perturbation:
            return 0
        stalled = np.flatnonzero(stall >= self.stall_iterations)
        if stalled.size == 0:
            return 0
        if stalled.size > self._limit:  # worst personal bests first
            stalled = stalled[np.argsort(-pbest_f[stalled], kind="stable")[: self._limit]]
        th = tent_step(self._tent[stalled], self.tent_phi)
        if np.any(np.abs(th - 0.5) >= 0.5 - 1e-12):  # reached the degenerate points 0 or 1: reseed
            bad = np.abs(th - 0.5) >= 0.5 - 1e-12
            th[bad] = rng.uniform(0.01, 0.99, size=int(bad.sum()))
        self._tent[stalled] = th
        alpha = self._alpha[n - 1]
        span = self.hi - self.lo
        p_hat = (gbest - self.lo) / span  # P_d normalised to [0, 1]
        psi = (1.0 - alpha) * p_hat + alpha * th  # ψ⁺
        x[stalled] = psi * span + self.lo  # I**, the carrier transform back
        v[stalled] = 0.0
        stall[stalled] = 0
        return int(stalled.size)
