"""The Markdown summary of a run from its ``episodes.jsonl`` and ``attempts.jsonl``: the paper's Table 5 (per
drug class successes / attempts, time per experiment), grasp success and declutter rates (mean ± s.d. over
seeds), failure causes, per-stage latency (median, p95) and simulation speed."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

STAGES = (
    "capture",
    "sr",
    "segmentation",
    "selection",
    "grasp",
    "pose",
    "ik_plan",
    "perception_total",
    "execute_wall",
)


def read_jsonl(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    out = []
    for line in path.read_text().splitlines():
        line = line.strip()
        if line:
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:
                continue  # a line cut by a kill: the episode is re-run on resume
    return out


def _ms(values) -> str:
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], float)
    return f"{np.median(v):.1f} / {np.percentile(v, 95):.1f}" if v.size else "-"


def _pm(values) -> str:
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], float)
    if not v.size:
        return "-"
    return f"{100 * v.mean():.1f} ± {100 * v.std(ddof=1 if v.size > 1 else 0):.1f} %"


def _renamed(attempts: list[dict]) -> str:
    """How many targets the closed jaws re-named (``Pipeline.class_from_jaw_gap``), and how many of those the
    referee's class of the lifted drug confirms."""
    renamed = [a for a in attempts if a.get("perceived_class")]
    judged = [a for a in renamed if a.get("held_class")]  # a drug that slipped before the check is not judged
    right = sum(1 for a in judged if a["held_class"] == a.get("target_class"))
    if not renamed:
        return "none re-named"
    return f"{right}/{len(judged)} (of {len(renamed)} re-named; the rest slipped before the class check)"


def _lost_row(episodes: list[dict], n_ok: int, n_att: int) -> str:
    """Drugs that ended on the table (neither tray nor box), and the grasp success with the placed ones among
    them counted as failures (the success judged at the release does not see a drug knocked out later)."""
    what = "| drugs lost (outside the tray and the box at the end): all / placed in the box first"
    if any("lost" not in e for e in episodes):
        return what + " | not recorded (episodes written before this field) |"
    lost = [d for e in episodes for d in e["lost"]]
    placed = sum(1 for d in lost if d[-1])
    ok = n_ok - placed
    return f"{what}; grasp success counting those as failures | {len(lost)} / {placed}; {ok}/{n_att} = " \
        f"{100 * ok / max(n_att, 1):.1f} % |"


def _from_source(attempts: list[dict], source: str) -> str:
    """Succeeded / executed grasps whose target came from ``source`` (``Target.source``)."""
    tried = [a for a in attempts if a.get("grasp_source") == source and a.get("executed")]
    return f"{sum(1 for a in tried if a['success'])}/{len(tried)}"


def _thinking_s(attempts: list[dict]) -> dict[int, float]:
    """Seconds each episode's looks spent in perception (wall, ``perception_total`` less the render ``capture``),
    by seed: the simulated time counts motions only; a real cell's arm waits for each look."""
    out: dict[int, float] = {}
    for a in attempts:
        t = a.get("timings_ms") or {}
        if "perception_total" in t:
            s = a.get("episode_seed")
            out[s] = out.get(s, 0.0) + max(t["perception_total"] - t.get("capture", 0.0), 0.0) / 1e3
    return out


def summarise(run_dir: str | Path, classes: list[str], title: str = "PharmaGrasp pick-and-place") -> str:
    run_dir = Path(run_dir)
    episodes = read_jsonl(run_dir / "episodes.jsonl")
    attempts = [a for a in read_jsonl(run_dir / "attempts.jsonl") if a.get("type") == "attempt"]
    seeds = {e["seed"] for e in episodes}
    attempts = [a for a in attempts if a["episode_seed"] in seeds]
    lines = [
        f"# {title}",
        "",
        f"Run folder `{run_dir}`: {len(episodes)} episodes (seeds "
        f"{min(seeds) if seeds else '-'}..{max(seeds) if seeds else '-'}).",
        "",
    ]
    if not episodes:
        return "\n".join(lines + ["No finished episode."])
    per_class = {c: [0, 0] for c in classes}
    for e in episodes:
        for c, (s, n) in e["per_class"].items():
            per_class.setdefault(c, [0, 0])
            per_class[c][0] += s
            per_class[c][1] += n
    lines += [
        "## Table 5 layout: successes / attempts per drug class",
        "",
        "| drug | " + " | ".join(per_class) + " |",
        "|---" * (len(per_class) + 1) + "|",
        "| success | " + " | ".join(f"{s}/{n}" for s, n in per_class.values()) + " |",
        "",
    ]
    shown = episodes[:10]
    lines += [
        "| experiment | " + " | ".join(str(e["seed"]) for e in shown) + " |",
        "|---" * (len(shown) + 1) + "|",
        "| time / min (sim) | " + " | ".join(f"{e['sim_time_s'] / 60:.2f}" for e in shown) + " |",
        "",
    ]
    sim_min = np.array([e["sim_time_s"] for e in episodes]) / 60
    rates = [e["successes"] / e["attempts"] if e["attempts"] else float("nan") for e in episodes]
    declutter = [e["removed"] / e["n_objects"] if e["n_objects"] else float("nan") for e in episodes]
    n_att = sum(e["attempts"] for e in episodes)
    n_ok = sum(e["successes"] for e in episodes)
    n_obj = sum(e["n_objects"] for e in episodes)
    n_rem = sum(e["removed"] for e in episodes)
    sim_s, wall_s = sum(e["sim_time_s"] for e in episodes), sum(e["wall_s"] for e in episodes)
    cleared = [e["sim_time_s"] / 60 for e in episodes if e["removed"] == e["n_objects"]]
    thinking = _thinking_s(attempts)
    cleared_thinking = [
        (e["sim_time_s"] + thinking.get(e["seed"], 0.0)) / 60 for e in episodes if e["removed"] == e["n_objects"]
    ]
    n_push, n_moved = sum(e.get("pushes", 0) for e in episodes), sum(e.get("pushes_moved", 0) for e in episodes)
    lines += [
        "## Rates over seeds",
        "",
        "| metric | value |",
        "|---|---|",
        f"| grasp success rate (successes / attempts), mean ± s.d. over episodes | {_pm(rates)} |",
        f"| grasp success, pooled | {n_ok}/{n_att} = {100 * n_ok / max(n_att, 1):.1f} % |",
        f"| declutter rate (removed / present), mean ± s.d. | {_pm(declutter)} |",
        f"| declutter, pooled | {n_rem}/{n_obj} = {100 * n_rem / max(n_obj, 1):.1f} % |",
        f"| wrong drugs in the box | {sum(e['wrong_in_box'] for e in episodes)} |",
        _lost_row(episodes, n_ok, n_att),
        f"| time per episode (sim), mean / max | {sim_min.mean():.2f} / {sim_min.max():.2f} min |",
        f"| time to clear the whole tray (sim), mean / median / max over {len(cleared)} cleared episodes | "
        + (f"{np.mean(cleared):.2f} / {np.median(cleared):.2f} / {np.max(cleared):.2f} min |" if cleared else "- |"),
        "| ... with each look's perception wall time added (the arm waits; segmentation to 3-D pose on this "
        "machine, the simulator's render excluded), median / max | "
        + (f"{np.median(cleared_thinking):.2f} / {np.max(cleared_thinking):.2f} min |" if cleared else "- |"),
        f"| grasps from the depth's own candidate (pipeline.grasp.top_fallback): succeeded / tried | "
        f"{_from_source(attempts, 'depth_top')} |",
        f"| grasps turned a quarter off the tray wall (pipeline.grasp.wall_turn): succeeded / tried | "
        f"{_from_source(attempts, 'wall_turn')} |",
        f"| pushes (inference.push): moved the drug / tried | {n_moved}/{n_push} |",
        f"| simulation speed (sim s / wall s, rendering and perception included) | {sim_s / max(wall_s, 1e-9):.2f} |",
        f"| loop errors (unexpected exceptions) | {sum(e.get('loop_errors', 0) for e in episodes)} |",
        f"| targets re-named by the jaw gap (grasp.jaw_class_check): right / judged | {_renamed(attempts)} |",
        "",
    ]
    ends: dict[str, int] = {}
    for e in episodes:
        ends[e["end"]] = ends.get(e["end"], 0) + 1
    causes: dict[str, int] = {}
    faults: dict[str, int] = {}
    for a in attempts:
        if a["cause"]:
            k = a["cause"].split(":")[0]
            causes[k] = causes.get(k, 0) + 1
        for f in a.get("faults", []):
            faults[f] = faults.get(f, 0) + 1
    lines += [
        "## Episode ends and failure causes",
        "",
        "| end | episodes |",
        "|---|---|",
        *[f"| {k} | {v} |" for k, v in sorted(ends.items())],
        "",
        "| cause | attempts |",
        "|---|---|",
        *[f"| {k} | {v} |" for k, v in sorted(causes.items())],
        "",
    ]
    if faults:
        lines += [
            "| injected fault | times |",
            "|---|---|",
            *[f"| {k} | {v} |" for k, v in sorted(faults.items())],
            "",
        ]
    orders = [e for e in episodes if e.get("order")]
    if orders:
        lines += ["## Orders", "", "| seed | order | unfilled |", "|---|---|---|"]
        lines += [f"| {e['seed']} | {e['order']} | {e['unfilled'] or 'filled'} |" for e in orders]
        lines += [""]
    lines += ["## Per-stage latency (wall ms, median / p95 over attempts)", "", "| stage | ms |", "|---|---|"]
    for s in STAGES:
        vals = [a["timings_ms"].get(s) for a in attempts if s in a.get("timings_ms", {})]
        if vals:
            lines.append(f"| {s} | {_ms(vals)} |")
    plans = [(k, p) for a in attempts for k, p in a.get("plan", {}).items()]
    if plans:
        lines += [
            "",
            "| trajectory | duration s (median / p95) | planning wall ms (median / p95) |",
            "|---|---|---|",
        ]
        for name in ("approach", "transfer", "retreat", "push_approach", "drag", "push_back"):
            d = [p["duration_s"] for k, p in plans if k == name]
            w = [1e3 * p["plan_wall_s"] for k, p in plans if k == name]
            if d:
                lines.append(f"| {name} | {np.median(d):.2f} / {np.percentile(d, 95):.2f} | {_ms(w)} |")
    return "\n".join(lines) + "\n"
