"""``python -m evaluation report=grasp checkpoint=...`` -- the grasp network through what is deployed.

For the model of ``checkpoint`` (a ``.ckpt``, exported into the report folder first, or an ``.onnx`` with its
card) on every target of the test split (isolated-target form, ``inference.grasp_detector.GraspDetector``):

- **rectangle metric** (Cornell: angle <= 30 deg mod pi, IoU > 0.25 against some positive) of the top-1 grasp, on
  the targets with at least one positive grasp; targets without one are their own category (how often the
  detector still proposes a grasp, and, when trialled, how often that grasp holds);
- **fps** in onnxruntime on ``report.threads`` threads, crop + network + decoding included, with ``uptime``;
- **physical trials** (``inference.sim.grasp_trial.run_trials``): the scene rebuilt in MuJoCo, the top-1 grasp
  executed by the free-floating gripper (approach, close, lift 10 cm, hold 1 s); success rate beside the
  rectangle metric and the disagreement table of the two;
- **Table 3 rows** (``report.study``, ``evaluation.reports.grasp_study``): IAFFGA / AFFGA (BCE) / GR-ConvNet
  trained at one budget for several seeds, mean +- s.d.; a re-run reuses finished runs;
- the onnxruntime speed of the paper's ResNet-101 configuration (``report.speed_configs``, untrained weights).

Writes ``grasp.md``, ``grasp.json``, ``targets.jsonl`` (one line per target) and ``samples.png``.
"""

from __future__ import annotations

import json
import os
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
from omegaconf import DictConfig
from tqdm import tqdm

from datasets.errors import ConfigError, DataError
from datasets.grasp_data import grasp_label, is_positive, read_depth_m, read_rgb
from datasets.grasp_maps import GraspLabel
from datasets.labelme import load_labelme
from datasets.splits import read_split
from evaluation.grasp_metrics import rectangle_correct
from inference.grasp_check import FingerCheck, order_by_finger_clearance
from inference.grasp_decode import GraspRect, draw_rects
from inference.grasp_detector import GraspDetector

TARGET_ACC, TARGET_PHYS, TARGET_FPS = 0.97, 0.95, 20.0


@dataclass
class Target:
    scene_dir: Path
    group_id: int
    cls: str
    mask: np.ndarray
    positives: list[GraspLabel]
    n_grasps: int
    negatives: list[tuple[GraspLabel, str]] = field(default_factory=list)  # (label, why it is no positive)


@dataclass
class SceneTargets:
    scene_dir: Path
    rgb: np.ndarray
    targets: list[Target] = field(default_factory=list)


def iter_scenes(root: Path, split: str, limit: int | None = None, ids: list[str] | None = None):
    """Yield the scenes of a split (or of the scene ``ids`` given) with their targets (every instance with a
    visible mask)."""
    ids = read_split(root, split)[: limit or None] if ids is None else ids
    for sid in ids:
        d = root / sid
        meta = json.loads((d / "meta.json").read_text())
        sample = load_labelme(d / f"{d.name}.json", class_map=sorted({i["class"] for i in meta["instances"]}),
                              load_image=False)  # fmt: skip
        masks = dict(zip(sample.group_ids, sample.masks))
        st = SceneTargets(d, read_rgb(d / "rgb.png"))
        for inst in meta["instances"]:
            m = masks.get(inst["group_id"])
            if m is None or not m.any():
                continue
            pos = [grasp_label(g) for g in inst.get("grasps", []) if is_positive(g)]
            neg = [(grasp_label(g), negative_kind(g)) for g in inst.get("grasps", []) if not is_positive(g)]
            st.targets.append(Target(d, int(inst["group_id"]), inst["class"], m, pos, len(inst.get("grasps", [])), neg))
        yield st


def negative_kind(g: dict) -> str:
    """Why a labelled grasp is no positive: a neighbour blocks a finger, another drug lies on it, or both."""
    if g.get("on_top"):
        return "on top, a finger blocked by a neighbour"
    return "under another drug" + ("" if g.get("collision_free") else ", and a finger blocked")


def wrong_kind(pred: GraspRect, t: Target) -> str:
    """What a wrong top-1 grasp is, by the labels it would match (the rectangle metric against the negatives)."""
    kinds = sorted({kind for g, kind in t.negatives if rectangle_correct(pred, [g])})
    return " / ".join(kinds) if kinds else "matches no labelled grasp"


def load_detector(path: str | Path, out_dir: Path, name: str, threads: int) -> GraspDetector:
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"checkpoint={path} does not exist; pass a grasp .ckpt or an exported .onnx")
    if path.suffix == ".ckpt":
        from training.export import export

        path = export(path, out_dir / "models", name=name)
    return GraspDetector.from_card(path.with_suffix(".json"), threads=threads)


def as_rect(g) -> GraspRect:
    return GraspRect(g.center_px[0], g.center_px[1], g.angle_rad, g.width_px, g.jaw_size_px or g.width_px / 2, g.score)


def rect_from_record(g: dict) -> GraspRect:
    w = float(g["width_px"])
    return GraspRect(g["center_px"][0], g["center_px"][1], g["angle_rad"], w, g.get("jaw_size_px") or w / 2, g["score"])


def score_targets(
    det: GraspDetector, root: Path, split: str, limit: int | None, desc: str = "targets",
    check: FingerCheck | None = None,
) -> list[dict]:  # fmt: skip
    """One record per target: category, chosen grasp (or the no-graspable-region reason), rectangle verdict.

    ``check``: the network's top-k (``check.top_k``, ``min_distance``, ``threshold``) re-ordered by the finger
    footprints on the scene's depth (``inference.grasp_check``); the record then also holds the network's own
    top-1 verdict (``net_top1_rect_correct``, under the card's decoding threshold). None: the network's top-1."""
    out = []
    n_scenes = len(read_split(root, split)[: limit or None])
    card_thr = float(det.decode_cfg.get("threshold", 0.0))
    for st in tqdm(iter_scenes(root, split, limit), total=n_scenes, desc=desc, unit="scene", disable=None):
        depth = None  # the scene's depth: for the finger check, and as input to an RGB-D model (card rgbd)
        if check is not None or det.use_depth:
            depth = read_depth_m(st.scene_dir / "depth.png", st.rgb.shape[:2])
        if check is not None:
            K = np.asarray(json.loads((st.scene_dir / "meta.json").read_text())["camera"]["K"], float)
        net_depth = depth if det.use_depth else None
        for t in st.targets:
            rec = {"scene_dir": str(t.scene_dir), "group_id": t.group_id, "class": t.cls,
                   "category": "positive" if t.positives else "no_positive", "n_positives": len(t.positives)}  # fmt: skip
            if check is None:
                res = det.detect_on_target(st.rgb, t.mask, depth=net_depth)
            else:
                res = det.detect_on_target(st.rgb, t.mask, depth=net_depth, top_k=check.top_k,
                                           decode_overrides=check.decode_overrides)
                if res:
                    top1 = res[0]
                    cands = list(res)
                    ordered, why = order_by_finger_clearance(cands, t.mask, depth, K, check)
                    slid = ordered[0] not in cands  # every candidate blocked, the pick slid along its jaws
                    rec["depth_check"] = {"n_candidates": len(res), "n_free": sum(not w for w in why) - slid,
                                          "pick_rank": -1 if slid else cands.index(ordered[0]),
                                          "slid": slid, "pick_block": why[0]}  # fmt: skip
                    if t.positives:
                        rec["net_top1_rect_correct"] = bool(
                            top1.score >= card_thr and rectangle_correct(as_rect(top1), t.positives))
                        rec["any_candidate_rect_correct"] = any(rectangle_correct(as_rect(g), t.positives) for g in res)
                    res = ordered
                elif t.positives:
                    rec["net_top1_rect_correct"] = rec["any_candidate_rect_correct"] = False
            if not res:
                rec |= {"grasp": None, "reason": res.reason, "rect_correct": False if t.positives else None}
            else:
                g = res[0]
                rec["grasp"] = {"center_px": list(g.center_px), "angle_rad": g.angle_rad, "width_px": g.width_px,
                                "jaw_size_px": g.jaw_size_px, "score": g.score}  # fmt: skip
                rect = as_rect(g)
                rec["rect_correct"] = bool(rectangle_correct(rect, t.positives)) if t.positives else None
                if rec["rect_correct"] is False:
                    rec["wrong_kind"] = wrong_kind(rect, t)
            out.append(rec)
    return out


def rect_accuracy(records: list[dict]) -> float:
    pos = [r for r in records if r["category"] == "positive"]
    return sum(bool(r["rect_correct"]) for r in pos) / max(len(pos), 1)


def uptime() -> str:
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True, timeout=5).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "uptime unavailable"


def time_detector(det: GraspDetector, root: Path, split: str, n: int, repeats: int = 3) -> dict:
    """Median ms of ``detect_on_target`` (crop + network + decode) and of the network alone, at the card size."""
    samples = []
    for st in iter_scenes(root, split, max(n // 2, 1)):
        d = read_depth_m(st.scene_dir / "depth.png", st.rgb.shape[:2]) if det.use_depth else None
        samples += [(st.rgb, t.mask, d) for t in st.targets if t.positives]
        if len(samples) >= n:
            break
    samples = samples[:n]
    if not samples:
        raise DataError(f"{root}/{split}: no target to time")
    for rgb, m, d in samples[:3]:
        det.detect_on_target(rgb, m, depth=d)
    full, net = [], []
    x = np.zeros((det.size, det.size, 3), np.uint8)
    # the network alone on a blank input of the card's form (a context-form model also takes the target's mask)
    net_extra = {}
    if det.use_depth:
        net_extra["depth"] = np.ones((det.size, det.size), np.float32)
    if det.context_px:
        net_extra["mask"] = np.zeros((det.size, det.size), bool)
        net_extra["mask"][det.size // 4 : 3 * det.size // 4, det.size // 4 : 3 * det.size // 4] = True
    c0 = time.process_time()
    for _ in range(repeats):
        for rgb, m, d in samples:
            t0 = time.perf_counter()
            det.detect_on_target(rgb, m, depth=d)
            full.append((time.perf_counter() - t0) * 1000)
            t0 = time.perf_counter()
            det.raw(x, **net_extra)
            net.append((time.perf_counter() - t0) * 1000)
    cpu_ms = (time.process_time() - c0) * 1000 / len(full)  # process CPU (all threads) per crop+network+decode + network
    ms = float(np.median(full))
    return {"ms_full": ms, "fps_full": 1000 / ms, "ms_network": float(np.median(net)), "n": len(full),
            "cpu_ms_per_frame_and_network": cpu_ms,
            "threads": det.session.get_session_options().intra_op_num_threads, "uptime": uptime()}  # fmt: skip


def physical(records: list[dict], max_targets: int | None, workers: int, seed: int, categories=("positive",)) -> dict:
    """Run the top-1 grasps of (a seeded subset per category of) the targets in MuJoCo; fills ``record["trial"]``."""
    from inference.grasp_pose import Grasp2D
    from inference.sim.grasp_trial import run_trials

    cand = []
    for cat in categories:  # ``max_targets`` per category, a seeded subset
        idx = [i for i, r in enumerate(records) if r["category"] == cat]
        if max_targets and len(idx) > max_targets:
            idx = np.random.default_rng(seed).choice(idx, int(max_targets), replace=False).tolist()
        cand += sorted(idx)
    items, idx = [], []
    for i in cand:
        g = records[i]["grasp"]
        if g is None:  # no grasp proposed: a failed pick without running anything
            records[i]["trial"] = {"success": False, "reason": f"no grasp proposed: {records[i]['reason']}"}
            continue
        items.append((records[i]["scene_dir"], records[i]["group_id"],
                      Grasp2D(tuple(g["center_px"]), g["angle_rad"], g["width_px"], g["score"], g["jaw_size_px"])))  # fmt: skip
        idx.append(i)
    for i, res in zip(idx, run_trials(items, workers=workers, progress=True)):
        records[i]["trial"] = {"success": bool(res.success), "reason": res.reason, "lift_m": res.lift_m,
                               "slip_m": res.slip_m}  # fmt: skip
    return {**summarise_physical(records), "trial_params": trial_params()}


def trial_params() -> dict:
    """The trials' settings (``inference.sim.grasp_trial.TrialParams``), recorded beside their results: a study
    row trialled under other settings is trialled again rather than averaged in (``grasp_study``)."""
    from dataclasses import asdict

    from inference.sim.grasp_trial import TrialParams

    return asdict(TrialParams())


def summarise_physical(records: list[dict]) -> dict:
    out = {}
    for cat in ("positive", "no_positive"):
        tr = [r for r in records if r["category"] == cat and "trial" in r]
        if not tr:
            continue
        succ = [r["trial"]["success"] for r in tr]
        d = {"n": len(tr), "success_rate": float(np.mean(succ))}
        reasons: dict[str, int] = {}
        for r in tr:
            if not r["trial"]["success"]:
                key = r["trial"]["reason"].split(":")[0]
                reasons[key] = reasons.get(key, 0) + 1
        d["failures"] = reasons
        if cat == "positive":
            rc = [bool(r["rect_correct"]) for r in tr]
            both = {
                "rect_ok_phys_ok": sum(a and b for a, b in zip(rc, succ)),
                "rect_ok_phys_fail": sum(a and not b for a, b in zip(rc, succ)),
                "rect_fail_phys_ok": sum(b and not a for a, b in zip(rc, succ)),
                "rect_fail_phys_fail": sum(not a and not b for a, b in zip(rc, succ)),
            }
            d["agreement"] = both
            d["disagreement_rate"] = (both["rect_ok_phys_fail"] + both["rect_fail_phys_ok"]) / len(tr)
            d["rect_acc_same_targets"] = float(np.mean(rc))
        out[cat] = d
    return out


def sample_figure(records: list[dict], root: Path, path: Path, n: int = 12) -> None:
    """A grid of 160x160 crops around targets: GT positives red, top-1 green; title = rect / physical verdict."""
    picks = [r for r in records if r["category"] == "positive"]
    bad = [r for r in picks if not r["rect_correct"] or not r.get("trial", {}).get("success", True)]
    chosen = (bad[: n // 2] + [r for r in picks if r not in bad][: n - min(len(bad), n // 2)])[:n]
    tiles = []
    for r in chosen:
        d = Path(r["scene_dir"])
        rgb = read_rgb(d / "rgb.png")
        meta = json.loads((d / "meta.json").read_text())
        inst = next(i for i in meta["instances"] if i["group_id"] == r["group_id"])
        gts = [grasp_label(g) for g in inst["grasps"] if is_positive(g)]
        preds = [rect_from_record(r["grasp"])] if r["grasp"] else []
        img = draw_rects(rgb, preds, gts)
        cx, cy = (int(preds[0].cx), int(preds[0].cy)) if preds else (int(gts[0].cx), int(gts[0].cy))
        x0, y0 = min(max(cx - 80, 0), img.shape[1] - 160), min(max(cy - 80, 0), img.shape[0] - 160)
        tile = cv2.resize(img[y0 : y0 + 160, x0 : x0 + 160], (240, 240), interpolation=cv2.INTER_NEAREST)
        phys = r.get("trial")
        label = f"rect {'ok' if r['rect_correct'] else 'X'}" + (f" phys {'ok' if phys['success'] else 'X'}" if phys else "")
        cv2.putText(tile, label, (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
        tiles.append(tile)
    if not tiles:
        return
    cols = 4
    while len(tiles) % cols:
        tiles.append(np.zeros_like(tiles[0]))
    rows = [np.concatenate(tiles[i : i + cols], 1) for i in range(0, len(tiles), cols)]
    cv2.imwrite(str(path), cv2.cvtColor(np.concatenate(rows, 0), cv2.COLOR_RGB2BGR))


def write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def earlier_main(path: Path, result: dict) -> dict:
    """``{"main": ...}`` from an earlier ``grasp.json`` of the same data and split, else ``{}``: training the
    Table 3 study in pieces (``report.study.models=[M] report.study.seeds=[S]``, no checkpoint) into the paper
    report's folder must not erase that folder's scores of the shipped model."""
    if not path.is_file():
        return {}
    try:
        old = json.loads(path.read_text())
    except ValueError:
        return {}
    same = all(old.get(k) == result[k] for k in ("data_root", "split"))
    return {"main": old["main"]} if same and "main" in old else {}


def run(cfg: DictConfig) -> Path:
    from evaluation.reports.grasp_render import render

    rc = cfg.report
    out = Path(str(cfg.report_dir))
    out.mkdir(parents=True, exist_ok=True)
    root = Path(str(rc.data_root))
    if not (root / "splits" / f"{rc.split}.txt").is_file():
        raise DataError(f"report.data_root={root}: no splits/{rc.split}.txt (generate with python -m sim_datagen)")
    result: dict = {"data_root": str(root), "split": rc.split}
    if cfg.checkpoint:
        det = load_detector(cfg.checkpoint, out, "main", int(rc.threads))
        check = FingerCheck.from_config(rc.get("depth_check"))
        records = score_targets(det, root, rc.split, rc.limit_scenes, "rect metric", check)
        main = {"checkpoint": str(cfg.checkpoint), "card": {k: det.card.get(k) for k in ("net", "loss", "data_version",
                "metrics", "parameters", "input")}, "rect_acc": rect_accuracy(records)}  # fmt: skip
        if check is not None:
            pos = [r for r in records if r["category"] == "positive"]
            main["depth_check"] = {"top_k": check.top_k, "min_distance": check.min_distance,
                                   "threshold": check.threshold,
                                   "rect_acc_net_top1": sum(r["net_top1_rect_correct"] for r in pos) / max(len(pos), 1),
                                   "rect_acc_best_candidate": sum(r["any_candidate_rect_correct"] for r in pos)
                                   / max(len(pos), 1),
                                   "picked_below_top1": sum(r.get("depth_check", {}).get("pick_rank", 0) > 0
                                                            for r in records),
                                   "all_blocked": sum(r.get("depth_check", {}).get("n_free", 1) == 0
                                                      for r in records),
                                   "slid": sum(r.get("depth_check", {}).get("slid", False) for r in records),
                                   "slide_px": list(check.slide_px), "blocked_order": check.blocked_order}  # fmt: skip
        main["n_positive"] = sum(r["category"] == "positive" for r in records)
        main["n_no_positive"] = sum(r["category"] == "no_positive" for r in records)
        main["no_positive_proposed"] = sum(r["category"] == "no_positive" and r["grasp"] is not None for r in records)
        reasons: dict[str, int] = {}
        for r in records:
            if r["category"] == "positive" and r["grasp"] is None:
                reasons[r["reason"]] = reasons.get(r["reason"], 0) + 1
        main["positive_no_grasp"] = reasons  # e.g. targets touching the image border
        wrong: dict[str, int] = {}
        for r in records:
            if "wrong_kind" in r:
                wrong[r["wrong_kind"]] = wrong.get(r["wrong_kind"], 0) + 1
        main["wrong_top1"] = dict(sorted(wrong.items(), key=lambda kv: -kv[1]))
        main["speed"] = time_detector(det, root, rc.split, int(rc.timing_targets))
        print(f"rect acc {main['rect_acc']:.4f} on {main['n_positive']} targets; {main['speed']['fps_full']:.1f} fps"
              + (f"; network top-1 alone {main['depth_check']['rect_acc_net_top1']:.4f}" if check else ""))
        if rc.physical.enabled:
            cats = ("positive", "no_positive") if rc.physical.no_positive else ("positive",)
            main["physical"] = physical(records, rc.physical.max_targets, int(rc.physical.workers), int(cfg.seed), cats)
        with open(out / "targets.jsonl", "w") as f:
            for r in records:
                f.write(json.dumps(r) + "\n")
        sample_figure(records, root, out / "samples.png")
        result["main"] = main
    else:  # a study-only call (a Table 3 piece) keeps the folder's main-model part
        result |= earlier_main(out / "grasp.json", result)
    if rc.study.enabled:
        from evaluation.reports.grasp_study import run_study

        result["study"] = run_study(cfg, out, root)
    if rc.speed_configs:
        from evaluation.reports.grasp_study import time_configs

        result["speed_configs"] = time_configs(rc.speed_configs, out, int(rc.threads), int(rc.speed_repeats))
    if not (cfg.checkpoint or rc.study.enabled or rc.speed_configs):
        raise ConfigError("nothing to report: pass checkpoint=..., report.study.enabled=true or report.speed_configs")
    write_atomic(out / "grasp.json", json.dumps(result, indent=2, default=float))
    md = render(result)
    if rc.study.enabled:  # Table 3 rows: had each run's validation curve flattened at the study's budget?
        from evaluation.reports.paper_measures import curve_status, render_curves

        runs = [out / "runs" / f"{m}_s{s}" for m in rc.study.models for s in rc.study.seeds]
        tol = float(rc.study.get("flat_tol", 0.005))
        md += "\n" + render_curves(curve_status(runs, tol), tol)
    write_atomic(out / "grasp.md", md)
    print(md)
    return out / "grasp.md"

