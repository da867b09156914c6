"""Benchmark the 3-5-3 planners: ms per plan (30 × 100, 6 joints), exact ms, and the gap to T*.

    python scripts/bench_planner.py [--repeats 30] [--problems 100] [--seeds 10]

Prints the load average with every figure: the machine is shared, and numpy's per-call overhead
(which dominates a 30-particle swarm) grows with the load; ``op_us`` is the cost of one tiny numpy
multiply measured alongside, as a load gauge.
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import timeit  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from inference.planner.constraints import BatchEvaluator  # noqa: E402
from inference.planner.planner import Planner, load_config  # noqa: E402
from inference.planner.problems import Cell, fixed_problem, random_problems  # noqa: E402


def load() -> str:
    return "load {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def op_us() -> float:
    a, b = np.random.rand(30, 6), np.random.rand(30, 6)
    return min(timeit.repeat(lambda: a * b, number=2000, repeat=5)) / 2000 * 1e6


def time_plans(planner: Planner, q, repeats: int, seed: int = 0) -> np.ndarray:
    walls = []
    for s in range(seed, seed + repeats):
        rng = np.random.default_rng(s)
        t0 = time.perf_counter()
        planner.plan(q, rng)
        walls.append((time.perf_counter() - t0) * 1e3)
    return np.asarray(walls)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--problems", type=int, default=100)
    ap.add_argument("--seeds", type=int, default=10)
    args = ap.parse_args()

    q, limits = fixed_problem()
    planners = {}
    for name in ("pso", "ipso", "exact"):
        p = Planner.from_config(load_config(name))
        planners[name] = Planner(p.optimiser, limits, p.kinematics)
    nopolish = Planner.from_config(load_config("exact", ["exact.polish=false", "exact.tolerance=1e-6"]))
    planners["exact (no polish)"] = Planner(nopolish.optimiser, limits, nopolish.kinematics)

    print(
        f"# bench_planner  cores={os.cpu_count()}  {load()}  numpy op_us={op_us():.2f} (idle machine: ~0.35)"
    )
    ev = BatchEvaluator(q, limits)
    t = np.random.default_rng(0).uniform(0.3, 2.0, (30, 3))
    calls = timeit.repeat(lambda: ev(t), number=1, repeat=3000)
    unit_min, unit_med = min(calls) * 1e6, float(np.median(calls)) * 1e6
    print(
        f"evaluator (30 particles, closed-form 3-5-3 coefficients + exact root-based maxima): min {unit_min:.0f} us/call "
        f"(least-disturbed of 3000 single calls), median {unit_med:.0f} us/call  {load()}"
    )
    # the swarm's own bookkeeping, with the evaluator replaced by a stub that returns fixed arrays
    k_stub, ok_stub = ev(t)

    class Stub:
        def __call__(self, x):
            return k_stub, ok_stub

    for name in ("pso", "ipso"):
        runs = timeit.repeat(
            lambda n=name: planners[n].optimiser.optimise(Stub(), np.random.default_rng(0)),
            number=1,
            repeat=50,
        )
        est = min(runs) * 1e3 + 101 * unit_min / 1e3
        print(
            f"{name}: swarm bookkeeping min {min(runs) * 1e3:.2f} ms/plan; uncontended estimate "
            f"(bookkeeping + 101 x evaluator min) {est:.1f} ms/plan  {load()}"
        )
    for name in ("exact", "exact (no polish)"):  # the exact search's work, for the timing below

        class Count:
            def __init__(self):
                self.calls, self.points = 0, 0

            def __call__(self, x):
                self.calls, self.points = self.calls + 1, self.points + len(x)
                return ev(x)

        counter = Count()
        planners[name].optimiser.optimise(counter)
        print(f"{name}: {counter.calls} batched evaluator calls, {counter.points} duration triples per plan")
    for planner in planners.values():
        planner.plan(q)  # warm-up
    # round robin, so that every planner sees the same (shared-machine) load
    timed = {name: [] for name in planners}
    for s in range(args.repeats):
        for name, planner in planners.items():
            timed[name].append(time_plans(planner, q, 1, seed=s)[0])
    for name, planner in planners.items():
        planner.plan(q, np.random.default_rng(0))
        walls = np.asarray(timed[name])
        T = planner.last.total_time  # seed 0
        target = 5.0 if name.startswith("exact") else 20.0
        verdict = "met" if np.median(walls) <= target else "NOT met"
        print(
            f"{name:18s} fixed problem T={T:.5f} s  plan ms: median {np.median(walls):.2f}  min {walls.min():.2f}  "
            f"p90 {np.percentile(walls, 90):.2f}  (target <= {target:.0f} ms: {verdict})  {load()}"
        )

    if args.problems > 0:
        ur5 = Planner.from_config(load_config("ipso"))
        probs, _ = random_problems(args.problems, 0, ur5.kinematics, ur5.limits, Cell())
        base = {n: Planner.from_config(load_config(n)) for n in ("pso", "ipso", "exact")}
        worst = {"pso": 0.0, "ipso": 0.0}
        walls = {"pso": [], "ipso": []}
        t0 = time.perf_counter()
        for i, qq in enumerate(probs):
            t_star = base["exact"].plan(qq).duration
            for name in worst:
                gaps = []
                for s in range(args.seeds):
                    w0 = time.perf_counter()
                    T = base[name].plan(qq, np.random.default_rng(1000 * i + s)).duration
                    walls[name].append((time.perf_counter() - w0) * 1e3)
                    gaps.append(T / t_star - 1)
                worst[name] = max(worst[name], float(np.median(gaps)))
        for name, g in worst.items():
            verdict = "met" if g <= 1e-3 else "NOT met"
            print(
                f"{name}: worst per-problem median gap to T* over {len(probs)} UR5 problems x {args.seeds} seeds = "
                f"{g:.2e} (target <= 1e-3: {verdict}); plan ms median {np.median(walls[name]):.2f}  {load()}"
            )
        print(f"gap study wall {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
