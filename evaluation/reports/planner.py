"""``python -m evaluation report=planner``: the 3-5-3 / IPSO trajectory-planning study.

Problems: the fixed test problem of REFERENCE.md (T* = 2.9194 s) and ``report.problems`` random
pick-and-place moves in the UR5 cell (inference/planner/problems.py, layout from conf/robot/ur5.yaml: tray at (0.45, 0, 0), dispensing
box beside it at (0.45, 0.39, 0); until issue 10's re-layout the box was at (0, 0.45, 0)). For each: the exact optimum T*, the un-optimised 3-5-3 ("before"), pso and ipso
with ``report.seeds`` seeds (best T, gap to T*, iterations to 1 % and 0.1 %, wall time per plan),
optionally the other constraint mode and an IPSO ablation, and the toppra reference (report only).
Writes report.md, results.json and PNG figures under cfg.report_dir.
"""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf
from tqdm import tqdm

from inference.planner.constraints import check
from inference.planner.limits import Limits
from inference.planner.planner import Planner, build_optimiser
from inference.planner.problems import Cell, fixed_problem, random_problems
from inference.planner.trajectory353 import Trajectory

from . import planner_plots as plots

METHODS = ("pso", "ipso")
ABLATIONS = {
    "ipso (all parts)": {},
    "− tent perturbation": {"perturbation": False},
    "− logistic init": {"chaotic_init": False},
    "− cosine inertia (w = 0.729)": {"nonlinear_inertia": False},
    "− dynamic c1/c2 (1.49445)": {"dynamic_learning": False},
}


def _planner_like(base: Planner, limits: Limits, optimiser=None) -> Planner:
    p = Planner(
        optimiser or base.optimiser,
        limits,
        base.kinematics,
        seed=0,
        default_durations=base.default_durations,
        max_duration=base.max_duration,
    )
    return p


def _first_within(curve: np.ndarray, t_star: float, rel: float) -> float:
    hit = np.flatnonzero(curve <= t_star * (1 + rel))
    return float(hit[0]) if hit.size else float("nan")


def _swarm_runs(planner: Planner, q, t_star: float, seeds: int, seed_base: int) -> dict:
    """Run ``seeds`` plans; per run: T, gap, it 1 %, it 0.1 %, wall ms, curve."""
    out = {"T": [], "gap": [], "it1": [], "it01": [], "wall_ms": [], "curves": []}
    for s in range(seeds):
        rng = np.random.default_rng(seed_base + s)
        t0 = time.perf_counter()
        traj = planner.plan(q, rng)
        wall = time.perf_counter() - t0
        curve = planner.last.curve
        out["T"].append(traj.duration)
        out["gap"].append(traj.duration / t_star - 1.0)
        out["it1"].append(_first_within(curve, t_star, 1e-2))
        out["it01"].append(_first_within(curve, t_star, 1e-3))
        out["wall_ms"].append(wall * 1e3)
        out["curves"].append(curve)
    return {k: np.asarray(v) for k, v in out.items()}


def _toppra(traj: Trajectory, limits: Limits, grid: int) -> dict:
    """toppra time-optimal retiming (ParametrizeConstAccel) of (a) the 3-5-3 path, (b) a clamped cubic
    spline through the four waypoints with knots at the 3-5-3 segment times."""
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    ta.setup_logging("WARNING")
    vlim = np.stack([-limits.velocity, limits.velocity], axis=1)
    alim = np.stack([-limits.acceleration, limits.acceleration], axis=1)
    ts = np.linspace(0.0, traj.duration, 400)
    paths = {
        "3-5-3 path": ta.SplineInterpolator(ts / traj.duration, traj.sample(ts)[0]),
        "cubic spline": ta.SplineInterpolator(traj.knots / traj.duration, traj.waypoints, bc_type="clamped"),
    }
    out = {}
    for name, path in paths.items():
        inst = algo.TOPPRA(
            [constraint.JointVelocityConstraint(vlim), constraint.JointAccelerationConstraint(alim)],
            path,
            gridpoints=np.linspace(0.0, 1.0, grid + 1),
            parametrizer="ParametrizeConstAccel",
        )
        jt = inst.compute_trajectory()
        if jt is None:
            out[name] = {"T": float("nan"), "acc_excess": float("nan")}
            continue
        tt = np.linspace(0.0, jt.duration, 4000)
        excess = (np.abs(jt(tt, 2)) / limits.acceleration).max() - 1.0
        out[name] = {"T": float(jt.duration), "acc_excess": float(excess)}
    return out


def _fmt(x, spec=".3f"):
    return "n/a" if x is None or (isinstance(x, float) and not np.isfinite(x)) else format(x, spec)


def run(cfg) -> Path:
    rc = cfg.report
    out_dir = Path(cfg.report_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    load_start = os.getloadavg()
    t_start = time.perf_counter()
    base = {name: Planner.from_config(rc.planners[name]) for name in ("pso", "ipso", "exact")}
    ur5_limits = base["ipso"].limits
    kin = base["ipso"].kinematics
    cell = Cell(
        **{k: tuple(v) if isinstance(v, list) or OmegaConf.is_list(v) else v for k, v in rc.cell.items()}
    )
    randoms, rejected = random_problems(int(rc.problems), int(rc.problem_seed), kin, ur5_limits, cell)
    fixed_q, fixed_limits = fixed_problem()
    problems = [("fixed (REFERENCE.md)", fixed_q, fixed_limits)]
    problems += [(f"random {i:03d}", q, ur5_limits) for i, q in enumerate(randoms)]
    seeds = int(rc.seeds)

    rows = []
    fixed_extra = {}
    for p_idx, (name, q, limits) in enumerate(tqdm(problems, desc="planner study", unit="problem")):
        exact = _planner_like(base["exact"], limits)
        t0 = time.perf_counter()
        opt = exact.plan(q)
        exact_ms = (time.perf_counter() - t0) * 1e3
        before = exact.baseline(q)
        row = {
            "problem": name,
            "T_star": opt.duration,
            "t_star": opt.durations.tolist(),
            "exact_ms": exact_ms,
            "T_before": before.duration,
            "feasible_exact": check(opt, limits).ok,
        }
        for m in METHODS:
            runs = _swarm_runs(_planner_like(base[m], limits), q, opt.duration, seeds, 1000 * p_idx)
            row[m] = runs
        if p_idx == 0:
            hist = {}
            for m in METHODS:
                opt_m = build_optimiser(
                    m,
                    {**OmegaConf.to_container(rc.planners[m].swarm), "record_positions": True},
                    rc.planners[m].get("improved"),
                )
                hist[m] = opt_m.optimise(
                    _planner_like(base[m], limits).evaluator(q), np.random.default_rng(0)
                ).positions
            ipso_traj = _planner_like(base["ipso"], limits).plan(q, np.random.default_rng(0))
            fixed_extra = {"hist": hist, "before": before, "after": ipso_traj, "limits": limits, "opt": opt}
        rows.append(row)

    # the other constraint mode and the IPSO ablation, on the first problems
    other = {}
    if rc.get("other_constraint", True):
        n_other = min(int(rc.get("other_constraint_problems", 20)), len(problems))
        for m in METHODS:
            sw = OmegaConf.to_container(rc.planners[m].swarm)
            mode = "repair" if sw["constraint"] == "penalty" else "penalty"
            optim = build_optimiser(m, {**sw, "constraint": mode}, rc.planners[m].get("improved"))
            res = [
                _swarm_runs(
                    _planner_like(base[m], problems[i][2], optim),
                    problems[i][1],
                    rows[i]["T_star"],
                    seeds,
                    1000 * i,
                )
                for i in tqdm(range(n_other), desc=f"{m} {mode}", unit="problem")
            ]
            other[f"{m} ({mode})"] = res
    ablation = {}
    if rc.get("ablation", True):
        n_abl = min(int(rc.get("ablation_problems", 20)), len(problems))
        sw = OmegaConf.to_container(rc.planners["ipso"].swarm)
        imp = OmegaConf.to_container(rc.planners["ipso"].improved)
        for label, change in ABLATIONS.items():
            optim = build_optimiser("ipso", sw, {**imp, **change})
            ablation[label] = [
                _swarm_runs(
                    _planner_like(base["ipso"], problems[i][2], optim),
                    problems[i][1],
                    rows[i]["T_star"],
                    seeds,
                    1000 * i,
                )
                for i in tqdm(range(n_abl), desc=f"ablation {label}", unit="problem")
            ]

    toppra = []
    if rc.get("toppra", True):
        n_top = min(int(rc.get("toppra_problems", len(problems))), len(problems))
        for i in tqdm(range(n_top), desc="toppra", unit="problem"):
            opt = Trajectory.from_durations(rows[i]["t_star"], problems[i][1])
            toppra.append(_toppra(opt, problems[i][2], int(rc.get("toppra_grid", 1000))))

    # timing of single plans on the fixed problem
    timing = {}
    for m in ("pso", "ipso", "exact"):
        p = _planner_like(base[m], fixed_limits)
        walls = []
        for s in range(int(rc.get("timing_repeats", 20))):
            t0 = time.perf_counter()
            p.plan(fixed_q, np.random.default_rng(s))
            walls.append((time.perf_counter() - t0) * 1e3)
        timing[m] = np.asarray(walls)

    figs = {
        "convergence_fixed": plots.convergence(
            {m: rows[0][m]["curves"] for m in METHODS},
            rows[0]["T_star"],
            out_dir / "convergence_fixed.png",
            "Fixed problem: best T vs iteration (30 particles)",
        ),
        "gap_curves": plots.gap_curves(
            {
                m: np.concatenate([r[m]["curves"] / r["T_star"] - 1.0 for r in rows[1:] or rows])
                for m in METHODS
            },
            out_dir / "convergence_random.png",
        ),
        "particles": plots.particle_evolution(
            fixed_extra["hist"], fixed_extra["opt"].durations, out_dir / "fig12a_particles.png"
        ),
        "profiles": plots.joint_profiles(
            fixed_extra["before"],
            fixed_extra["after"],
            fixed_extra["limits"],
            out_dir / "fig12b_profiles.png",
        ),
    }
    elapsed = time.perf_counter() - t_start
    summary = _summarise(rows, other, ablation, toppra, timing)
    md = _markdown(cfg, rows, summary, figs, rejected, cell, load_start, os.getloadavg(), elapsed, seeds)
    result = {"summary": summary, "problems": [_jsonable(r) for r in rows]}
    _write(out_dir / "results.json", json.dumps(result, indent=1))
    path = out_dir / "report.md"
    _write(path, md)
    return path


def _jsonable(row: dict) -> dict:
    out = {}
    for k, v in row.items():
        if isinstance(v, dict):
            out[k] = {kk: np.asarray(vv).tolist() for kk, vv in v.items() if kk != "curves"}
        elif isinstance(v, (np.floating, np.bool_)):
            out[k] = v.item()
        else:
            out[k] = v
    return out


def _write(path: Path, text: str) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _method_stats(runs: list[dict]) -> dict:
    """Aggregate a list of per-problem run dicts."""
    med_gap = np.array([np.median(r["gap"]) for r in runs])
    it1 = np.concatenate([r["it1"] for r in runs])
    it01 = np.concatenate([r["it01"] for r in runs])
    wall = np.concatenate([r["wall_ms"] for r in runs])
    return {
        "problems": len(runs),
        "runs": int(it1.size),
        "median_gap_median": float(np.median(med_gap)),
        "median_gap_max": float(med_gap.max()),
        "share_within_0.1pct": float(np.mean(med_gap <= 1e-3)),
        "worst_run_gap": float(max(r["gap"].max() for r in runs)),
        "it1_median": float(np.nanmedian(it1)) if np.isfinite(it1).any() else float("nan"),
        "it1_mean": float(np.nanmean(it1)) if np.isfinite(it1).any() else float("nan"),
        "it1_never": int(np.sum(~np.isfinite(it1))),
        "it01_median": float(np.nanmedian(it01)) if np.isfinite(it01).any() else float("nan"),
        "it01_mean": float(np.nanmean(it01)) if np.isfinite(it01).any() else float("nan"),
        "it01_never": int(np.sum(~np.isfinite(it01))),
        "wall_ms_median": float(np.median(wall)),
        "wall_ms_p90": float(np.percentile(wall, 90)),
    }


def _summarise(rows, other, ablation, toppra, timing) -> dict:
    s = {"fixed": {}, "random": {}, "other": {}, "ablation": {}, "toppra": {}, "timing": {}}
    s["fixed"] = {m: _method_stats([rows[0][m]]) for m in METHODS}
    s["fixed"]["T_star"] = rows[0]["T_star"]
    s["fixed"]["t_star"] = rows[0]["t_star"]
    s["fixed"]["T_before"] = rows[0]["T_before"]
    s["fixed"]["T_ipso_median"] = float(np.median(rows[0]["ipso"]["T"]))
    randoms = rows[1:] or rows
    s["random"] = {m: _method_stats([r[m] for r in randoms]) for m in METHODS}
    s["random"]["T_star_mean"] = float(np.mean([r["T_star"] for r in randoms]))
    s["random"]["T_before_mean"] = float(np.mean([r["T_before"] for r in randoms]))
    s["random"]["saved_exact_mean"] = float(np.mean([r["T_before"] - r["T_star"] for r in randoms]))
    s["random"]["saved_ipso_mean"] = float(
        np.mean([r["T_before"] - np.median(r["ipso"]["T"]) for r in randoms])
    )
    s["random"]["exact_ms_median"] = float(np.median([r["exact_ms"] for r in rows]))
    s["random"]["all_exact_feasible"] = bool(all(r["feasible_exact"] for r in rows))
    s["other"] = {k: _method_stats(v) for k, v in other.items()}
    s["ablation"] = {k: _method_stats(v) for k, v in ablation.items()}
    if toppra:
        for name in toppra[0]:
            T = np.array([t[name]["T"] for t in toppra])
            ratio = T / np.array([rows[i]["T_star"] for i in range(len(toppra))])
            exc = np.array([t[name]["acc_excess"] for t in toppra])
            s["toppra"][name] = {
                "fixed_T": float(T[0]),
                "ratio_mean": float(np.nanmean(ratio[1:] if len(ratio) > 1 else ratio)),
                "acc_excess_max": float(np.nanmax(exc)),
                "n": int(len(T)),
            }
    s["timing"] = {
        m: {"median_ms": float(np.median(w)), "p90_ms": float(np.percentile(w, 90))}
        for m, w in timing.items()
    }
    return s


def _markdown(cfg, rows, s, figs, rejected, cell, load0, load1, elapsed, seeds) -> str:
    rc = cfg.report
    sw = rc.planners.ipso.swarm
    fx, rd = s["fixed"], s["random"]
    L = []
    L.append("# 3-5-3 trajectory planning: improved PSO vs standard PSO vs exact optimum\n")
    L.append(
        f"{len(rows) - 1} random pick-and-place problems + the fixed REFERENCE.md problem; "
        f"{sw.n_particles} particles × {sw.n_iterations} iterations × {seeds} seeds per problem and optimiser; "
        f"constraint handling `{sw.constraint}`. Machine: {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, load average {load0[0]:.2f} at start and {load1[0]:.2f} at the end "
        f"(shared machine: wall times are inflated by the load). Study wall time {elapsed:.0f} s.\n"
    )
    L.append("## Cell and problems\n")
    L.append(
        f"Tray centre {list(cell.tray_centre)} m (picks over {list(cell.tray_size)} m), dispensing box centre "
        f"{list(cell.box_centre)} m (places over {list(cell.box_size)} m), tool pointing down, grasp "
        f"{cell.grasp_height} m / release {cell.place_height} m above the floor, lift-off and set-down "
        f"{cell.approach_height} m above those; waypoints from the analytic UR5 IK, nearest solution chained "
        f"from the home posture. {rejected} draws were out of reach and redrawn. Limits: UR5 defaults "
        f"(π rad/s, π rad/s², ±2π); the fixed problem uses REFERENCE.md's 3.14 rad/s and 4 rad/s².\n"
    )
    L.append("## Fixed problem (REFERENCE.md: T* = 2.9194 s at t = (0.7149, 1.2600, 0.9445))\n")
    L.append("| | T [s] | segment times [s] |\n|---|---|---|")
    L.append(f"| exact | {fx['T_star']:.5f} | {', '.join(f'{x:.4f}' for x in fx['t_star'])} |")
    for m in METHODS:
        T = rows[0][m]["T"]
        L.append(
            f"| {m} (median of {len(T)} seeds) | {np.median(T):.5f} | gap {np.median(rows[0][m]['gap']):.2e} |"
        )
    L.append(
        f"| before (default durations {list(rc.planners.ipso.default_durations)}) | {fx['T_before']:.4f} | |"
    )
    L.append(
        f"\nTime saved by planning (ipso): **{fx['T_before'] - fx['T_ipso_median']:.3f} s** (paper: 1.1 s).\n"
    )
    L.append("## Optimisers over the random problems\n")
    L.append(
        "Gap = T / T* − 1 (per problem the median over seeds, then median / max over problems); iterations = first "
        "iteration whose best feasible T is within 1 % / 0.1 % of T* (median and mean over all runs; 'never' = runs "
        "that did not get there in the budget); wall time = one full `Planner.plan` call.\n"
    )
    L.append(
        "| set | optimiser | median gap | max problem gap | problems within 0.1 % | it → 1 % (median / mean) | "
        "it → 0.1 % (median / mean) | never 1 % / 0.1 % | wall ms (median / p90) |"
    )
    L.append("|---|---|---|---|---|---|---|---|---|")

    def line(setname, name, st):
        return (
            f"| {setname} | {name} | {st['median_gap_median']:.2e} | {st['median_gap_max']:.2e} | "
            f"{100 * st['share_within_0.1pct']:.0f} % | {_fmt(st['it1_median'], '.0f')} / {_fmt(st['it1_mean'], '.1f')} | "
            f"{_fmt(st['it01_median'], '.0f')} / {_fmt(st['it01_mean'], '.1f')} | {st['it1_never']} / {st['it01_never']} | "
            f"{st['wall_ms_median']:.1f} / {st['wall_ms_p90']:.1f} |"
        )

    for m in METHODS:
        L.append(line("fixed", m, fx[m]))
    for m in METHODS:
        L.append(line(f"random ({rd[m]['problems']})", m, rd[m]))
    for k, st in s["other"].items():
        L.append(line(f"first {st['problems']}", k, st))
    L.append("")
    p1, i1 = rd["pso"]["it1_median"], rd["ipso"]["it1_median"]
    agrees = np.isfinite(p1) and np.isfinite(i1) and i1 < p1
    L.append(
        f"**Paper claim (IPSO ≈ 25 iterations vs PSO ≈ 55):** measured to within 1 % of T*, IPSO needs a median "
        f"{_fmt(i1, '.0f')} iterations and PSO {_fmt(p1, '.0f')} (to 0.1 %: {_fmt(rd['ipso']['it01_median'], '.0f')} vs "
        f"{_fmt(rd['pso']['it01_median'], '.0f')}). "
        + (
            "This agrees with the direction of the claim (IPSO converges faster)."
            if agrees
            else "This does **not** agree with the claim: on these problems the improved PSO converges no faster "
            "than the standard PSO. Its high early inertia (0.86) and small early social factor (c2 = 0.3) keep the "
            "swarm exploring longer by design; the ablation below shows which parts cost and which help."
        )
        + "\n"
    )
    L.append("## Before vs after planning\n")
    L.append(
        f"Random problems: mean T before (default durations, scaled up where infeasible) {rd['T_before_mean']:.3f} s, "
        f"mean T* {rd['T_star_mean']:.3f} s; mean saving {rd['saved_ipso_mean']:.3f} s with ipso, "
        f"{rd['saved_exact_mean']:.3f} s at the exact optimum. Fixed problem: see above. The paper reports −1.1 s "
        f"for its own (unstated) defaults; the saving depends entirely on how conservative the defaults are.\n"
    )
    L.append("## Exact optimum and timing\n")
    L.append(
        f"`exact` median {rd['exact_ms_median']:.1f} ms per plan over all problems; every exact plan passes the exact "
        f"check: {rd['all_exact_feasible']}. Single plans on the fixed problem, repeated:\n"
    )
    L.append("| optimiser | median ms | p90 ms |\n|---|---|---|")
    for m, t in s["timing"].items():
        L.append(f"| {m} | {t['median_ms']:.1f} | {t['p90_ms']:.1f} |")
    L.append("")
    if s["ablation"]:
        L.append("## IPSO ablation (each part switched off, first problems)\n")
        L.append(
            "| variant | median gap | max problem gap | it → 1 % median | it → 0.1 % median | never 0.1 % |"
        )
        L.append("|---|---|---|---|---|---|")
        for k, st in s["ablation"].items():
            L.append(
                f"| {k} | {st['median_gap_median']:.2e} | {st['median_gap_max']:.2e} | {_fmt(st['it1_median'], '.0f')} | "
                f"{_fmt(st['it01_median'], '.0f')} | {st['it01_never']} |"
            )
        L.append("")
    if s["toppra"]:
        L.append("## toppra reference (time-optimal retiming, ParametrizeConstAccel, report only)\n")
        L.append(
            "| path | fixed problem T [s] | mean T / T*(3-5-3) over random | max acceleration excess (sampled) |"
        )
        L.append("|---|---|---|---|")
        for k, t in s["toppra"].items():
            L.append(
                f"| {k} | {t['fixed_T']:.3f} | {t['ratio_mean']:.3f} | {100 * t['acc_excess_max']:.2f} % |"
            )
        L.append(
            "\ntoppra retimes a fixed geometric path with no end-acceleration or C² constraints, so it is shorter "
            "than any 3-5-3 with zero boundary accelerations; it is context, not a competitor.\n"
        )
    L.append("## Figures\n")
    for key, title in (
        ("convergence_fixed", "Convergence on the fixed problem (mean ± std, light: min-max over seeds)"),
        ("gap_curves", "Convergence over the random problems (median, 10-90 % band)"),
        ("particles", "Fig. 12(a)-style particle position evolution"),
        (
            "profiles",
            "Fig. 12(b)-style position / velocity / acceleration per joint, before vs after, limits dashed",
        ),
    ):
        L.append(f"### {title}\n\n![{key}]({Path(figs[key]).name})\n")
    return "\n".join(L) + "\n"
