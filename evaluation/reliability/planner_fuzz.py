"""Part 3: the planner on many random problems (random limits, random waypoints inside them, TCP cap on/off).

Every returned trajectory is checked twice, independently of the planner's own final check: the exact check
(``inference.planner.check``: |v|, |a| maxima and the position range from derivative roots) and dense
sampling (``Trajectory.sample`` at ``dense`` points: |qd|, |qdd|, q against the limits, and the TCP speed by
forward kinematics when the cap is on). A ``PlanningError`` (or the waypoint check's ``ValueError``) is the
clear answer to an infeasible problem and must say why; anything else is an unhandled exception.
Besides uniform problems a share are degenerate on purpose: zero-length moves (all waypoints equal, the
re-plan at the goal), moves 1e-12 rad apart, one joint at its limit, waypoints on the limits, tiny limits.
"""

from __future__ import annotations

import time

import numpy as np

from evaluation.reliability.common import Row

OPTIMISERS = ("ipso", "pso", "exact")
# problem i uses MIX[i % 4]: half the problems on exact (what the episode loop plans with, conf/infer.yaml),
# a quarter each on the paper's improved PSO and the standard PSO
MIX = ("exact", "ipso", "exact", "pso")
KINDS = ("uniform", "uniform", "uniform", "uniform", "zero", "tiny", "at_limit", "tight", "one_joint")
RTOL = 1e-6  # dense sampling: max <= limit (1 + RTOL) (the exact check's own tolerance is 1e-9)


def random_problem(rng: np.random.Generator, kind: str):
    """(waypoints (4, 6), Limits) of one random problem of ``kind``."""
    from inference.planner.limits import Limits

    vel = rng.uniform(0.2, 2 * np.pi, 6)
    acc = rng.uniform(0.2, 4 * np.pi, 6)
    half = rng.uniform(0.5, 2 * np.pi, 6)
    centre = rng.uniform(-1.0, 1.0, 6)
    lo, hi = centre - half, centre + half
    if kind == "tight":  # slow joints: many problems need longer than max_duration -> PlanningError
        vel, acc = vel * 1e-2, acc * 1e-3
    q = rng.uniform(lo + 0.05 * half, hi - 0.05 * half, (4, 6))
    if kind == "zero":
        q[:] = q[0]
    elif kind == "tiny":
        q[:] = q[0] + np.arange(4)[:, None] * 1e-12
    elif kind == "at_limit":  # waypoints on the limit: the 3-5-3 overshoots it for most ratios
        j = rng.integers(6)
        q[1:3, j] = hi[j]
    elif kind == "one_joint":
        q[:, 1:] = q[0, 1:]
    cap = float(rng.uniform(0.05, 1.5)) if rng.random() < 0.5 else None
    return q, Limits.build(6, vel, acc, lo, hi, cap)


def dense_violations(traj, limits, tcp_speed_fn, samples: int) -> list[str]:
    t = np.linspace(0.0, traj.duration, samples)
    q, qd, qdd = traj.sample(t)
    out = []
    if not (np.isfinite(q).all() and np.isfinite(qd).all() and np.isfinite(qdd).all()):
        return ["non-finite samples"]
    v, a = np.abs(qd).max(0), np.abs(qdd).max(0)
    for j in np.flatnonzero(v > limits.velocity * (1 + RTOL)):
        out.append(f"joint {j} |v| {v[j]:.6g} > {limits.velocity[j]:.6g}")
    for j in np.flatnonzero(a > limits.acceleration * (1 + RTOL)):
        out.append(f"joint {j} |a| {a[j]:.6g} > {limits.acceleration[j]:.6g}")
    tol = 1e-9 * np.maximum(1.0, limits.position_max - limits.position_min)
    bad = (q.min(0) < limits.position_min - tol) | (q.max(0) > limits.position_max + tol)
    for j in np.flatnonzero(bad):
        out.append(f"joint {j} position leaves [{limits.position_min[j]:.4g}, {limits.position_max[j]:.4g}]")
    if limits.tcp_speed is not None:
        s = float(tcp_speed_fn(q, qd).max())
        if s > limits.tcp_speed * (1 + 1e-3):  # the planner samples the TCP cap too (2000 / segment)
            out.append(f"TCP {s:.6g} m/s > cap {limits.tcp_speed:.6g}")
    if not np.allclose(q[[0, -1]], traj.waypoints[[0, 3]], atol=1e-9):
        out.append("does not start/end at the waypoints")
    return out


def _run_range(start: int, stop: int, seed: int, dense: int, progress: bool) -> dict:
    """Problems ``start .. stop-1``; problem i draws from its own generator ``(seed, i)``, so any split of the
    range over processes plans exactly the same problems."""
    from tqdm import tqdm

    from inference.kinematics import UR5
    from inference.planner import check
    from inference.planner.planner import Planner, PlanningError, build_optimiser, load_config

    cfgs = {name: load_config(name) for name in OPTIMISERS}
    optimisers = {
        name: build_optimiser(name, c.get("swarm"), c.get("improved"), c.get("exact")) for name, c in cfgs.items()
    }
    kin = UR5.with_tool_offset([0.0, 0.0, 0.15])
    out = {"cases": 0, "clear_errors": 0, "accepted": 0, "crashes": 0, "failures": [], "reasons": {},
           "per_kind": {}, "times": []}  # fmt: skip
    for i in tqdm(range(start, stop), desc=f"planner problems {start}-{stop}", disable=not progress, mininterval=2):
        rng = np.random.default_rng([seed, i])
        name = MIX[i % len(MIX)]
        kind = KINDS[rng.integers(len(KINDS))]
        q, limits = random_problem(rng, kind)
        planner = Planner(optimisers[name], limits, kin, seed=i, max_duration=60.0)
        out["cases"] += 1
        stats = out["per_kind"].setdefault(kind, [0, 0, 0])  # planned, PlanningError, failures
        t0 = time.perf_counter()
        try:
            traj = planner.plan(q)
        except PlanningError as e:
            out["times"].append(time.perf_counter() - t0)
            out["clear_errors"] += 1
            stats[1] += 1
            why = str(e).split(";")[0].split(":")[1].strip()[:60] if ":" in str(e) else str(e)[:60]
            key = "max_duration" if "max_duration" in str(e) else "position" if "position" in str(e) else why
            out["reasons"][key] = out["reasons"].get(key, 0) + 1
            if not str(e).startswith("planner:"):
                out["crashes"] += 1
                out["failures"].append(f"problem {i} ({kind}, {name}): PlanningError without a reason: {e}")
            continue
        except Exception as e:  # noqa: BLE001
            out["crashes"] += 1
            stats[2] += 1
            out["failures"].append(f"problem {i} ({kind}, {name}): {type(e).__name__}: {e}"[:300])
            continue
        out["times"].append(time.perf_counter() - t0)
        stats[0] += 1
        report = check(traj, limits, planner.tcp)
        bad = report.violations + dense_violations(traj, limits, kin.tcp_speed, dense)
        if bad:
            out["crashes"] += 1
            stats[2] += 1
            out["failures"].append(f"problem {i} ({kind}, {name}, cap {limits.tcp_speed}): limit violation {bad[:3]}")
        else:
            out["accepted"] += 1
    return out


def run(n: int = 10_000, seed: int = 0, dense: int = 2001, progress: bool = True, workers: int = 1) -> Row:
    """``n`` random problems, split into ``workers`` processes (the problems do not depend on the split)."""
    row = Row("3 planner: random problems")
    t_all = time.perf_counter()
    workers = max(1, min(int(workers), n))
    bounds = np.linspace(0, n, workers + 1).astype(int)
    if workers == 1:
        parts = [_run_range(0, n, seed, dense, progress)]
    else:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn")) as pool:
            futures = [pool.submit(_run_range, int(a), int(b), seed, dense, progress and k == 0)
                       for k, (a, b) in enumerate(zip(bounds[:-1], bounds[1:]))]  # fmt: skip
            parts = [f.result() for f in futures]
    reasons: dict[str, int] = {}
    per_kind: dict[str, list[int]] = {}
    times: list[float] = []
    for part in parts:
        for k in ("cases", "clear_errors", "accepted", "crashes"):
            setattr(row, k, getattr(row, k) + part[k])
        row.failures += part["failures"]
        times += part["times"]
        for k, v in part["reasons"].items():
            reasons[k] = reasons.get(k, 0) + v
        for k, v in part["per_kind"].items():
            per_kind[k] = [a + b for a, b in zip(per_kind.get(k, [0, 0, 0]), v)]
    row.seconds = time.perf_counter() - t_all
    t = np.asarray(times) * 1e3 if times else np.zeros(1)
    row.notes.append(
        f"{n} problems in {workers} process(es) (optimisers in turn {'/'.join(MIX)}; TCP cap on in about half): "
        f"{row.accepted} planned and passed the exact check and {dense}-point dense sampling, {row.clear_errors} "
        f"PlanningError; plan() time per problem median {np.median(t):.1f} ms, mean {t.mean():.1f} ms, p99 "
        f"{np.percentile(t, 99):.1f} ms (whole part incl. checks {1e3 * row.seconds / max(n, 1):.1f} ms wall per "
        f"problem)"
    )
    row.notes.append(
        "per kind (planned / PlanningError / failed): "
        + ", ".join(f"{k} {v[0]}/{v[1]}/{v[2]}" for k, v in sorted(per_kind.items()))
    )
    row.notes.append("PlanningError reasons: " + ", ".join(f"{k} x{v}" for k, v in sorted(reasons.items())))
    return row
