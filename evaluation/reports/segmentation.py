"""``python -m evaluation report=segmentation checkpoint=<best.ckpt | model.onnx | [a, b, ...]>``

Mask mAP50 and mAP50-95 per class and overall (pycocotools COCOeval, iouType="segm"), precision and recall at
a chosen confidence (greedy matching at mask IoU 0.5), in the layout of the paper's Tables 1-2: rows are
models, columns the drug classes, then P and R. Every model goes through the deployed path: a checkpoint is
first exported to ONNX (``training.export``) and then run by ``inference.Segmenter`` (onnxruntime + numpy
NMS + mask assembly), so the figures are those of the exported model.

Writes into ``cfg.report_dir``: ``segmentation.md``, ``metrics.json``, ``overlays.png`` (ground truth | prediction
for the first test images) and the same as ``overlays.rrd`` (rerun), and the exported ``models/`` of checkpoints.
"""

from __future__ import annotations

import json
import os
import time
import warnings
from pathlib import Path

import cv2
import numpy as np
from omegaconf import DictConfig, ListConfig, OmegaConf
from tqdm import tqdm

from datasets.errors import ConfigError, DataError

VARIANT_NAMES = {  # (spp, neck) -> the paper's row names (Table 2)
    ("sppf", "fpn_pan"): "YOLOv5",
    ("e_a_sppfcspc", "fpn_pan"): "YOLOv5+E-A-SPPFCSPC",
    ("sppf", "bifpnc"): "YOLOv5+BiFPNC",
    ("e_a_sppfcspc", "bifpnc"): "YOLO-EASB",
}


def row_name(card: dict, fallback: str) -> str:
    """The paper's name of a model from its card's architecture fields, e.g. 'YOLO-EASB (n)'."""
    arch = {**card, **(card.get("model_cfg") or {})}
    name = VARIANT_NAMES.get((arch.get("spp"), arch.get("neck")))
    if name is None:
        return fallback
    return f"{name} ({arch['scale']})" if arch.get("scale") else name


def as_list(value) -> list[str]:
    if value is None:
        return []
    if isinstance(value, (list, tuple, ListConfig)):
        return [str(v) for v in value]
    return [str(value)]


def export_checkpoint(path: Path, out_dir: Path, input_hw: tuple[int, int] | None) -> Path:
    """Export a Lightning checkpoint to ``out_dir`` (ONNX + card, as ``python -m training.export`` does), at
    ``input_hw``, or by default at the module's own export size (the square letterbox of its training imgsz,
    what its training-time test used: objects keep the scale the network was trained at)."""
    from training.export import load_module  # evaluation may import training; inference never does

    module = load_module(path)
    if input_hw is None:
        module.hparams.export_size = None  # the module's own default: the training letterbox
        input_hw = module.export_hw()
    module.hparams.export_size = [int(v) for v in input_hw]
    name = f"{path.parent.parent.name}_{path.stem}" if path.parent.name == "checkpoints" else path.stem
    name = name.replace("=", "-")
    out_dir.mkdir(parents=True, exist_ok=True)
    card = module.export_onnx(out_dir, name)
    card.setdefault("checkpoint", str(path))
    write_atomic(out_dir / f"{name}.json", json.dumps(card, indent=2))
    return out_dir / f"{name}.onnx"


def checkpoint_classes(path: Path) -> list[str]:
    """Class names of a model: from its card (ONNX) or its checkpoint's hyper-parameters."""
    if not path.exists():
        raise ConfigError(
            f"checkpoint={path} does not exist; pass a best-*.ckpt from outputs/ or a models/*.onnx"
        )
    if path.suffix in (".onnx", ".json"):
        from inference.segmenter import _read_card

        return [str(c) for c in _read_card(path.with_suffix(".json"))["classes"]]
    from datasets.seg_data import resolve_classes
    from training.export import checkpoint_class, read_checkpoint
    from training.segmentation import SegmentationModule

    ckpt = read_checkpoint(path)  # a damaged or foreign file: one ConfigError naming it
    if not issubclass(checkpoint_class(path, ckpt), SegmentationModule):
        raise ConfigError(f"checkpoint={path} holds a {ckpt['pharmagrasp_class']}, not a segmentation model")
    return resolve_classes((ckpt.get("hyper_parameters") or {}).get("classes"))


def input_hw(value) -> tuple[int, int] | None:
    if value is None:
        return None
    return (int(value), int(value)) if isinstance(value, int) else tuple(int(v) for v in value)


def load_split(rc: DictConfig, class_names: list[str]) -> tuple[list, list[tuple[Path, str]]]:
    """LabelMe samples (images loaded) of ``rc.split`` under ``rc.data_root``, plus the files that failed."""
    from datasets.labelme import LabelmeWarning, load_labelme
    from datasets.seg_data import split_files

    root = Path(str(rc.data_root))
    files = split_files(root, float(rc.val_fraction), float(rc.test_fraction), int(rc.split_seed))
    if rc.split not in files:
        raise ConfigError(f"report.split={rc.split!r}: choose one of {', '.join(files)}")
    files = files[rc.split][: rc.limit or None]
    if not files:
        raise DataError(
            f"{root}: the {rc.split} split is empty; generate more scenes or set report.split=val"
        )
    samples, bad = [], []
    for f in tqdm(files, desc=f"load {rc.split}", unit="img", disable=None, leave=False):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", LabelmeWarning)
                samples.append(load_labelme(f, class_names, load_image=True))
        except DataError as err:
            bad.append((f, str(err)))
    return samples, bad


def evaluate_onnx(onnx_path: Path, samples: list, rc: DictConfig, keep_dets: int = 0) -> tuple[dict, list]:
    """Run the exported model on ``samples`` and score it; returns (metrics, first ``keep_dets`` Detections)."""
    from datasets.coco import predictions_to_coco, to_coco
    from evaluation.coco_eval import evaluate
    from inference.segmenter import Segmenter

    seg = Segmenter.from_card(
        onnx_path,
        conf=float(rc.conf),
        iou=float(rc.iou),
        max_det=int(rc.max_det),
        imgsz=input_hw(rc.imgsz),
        threads=int(rc.threads),
        multi_label=bool(rc.multi_label),
    )
    names = [str(c) for c in rc.get("classes") or seg.class_names]
    if names != seg.class_names:
        raise ConfigError(
            f"{onnx_path}: the model's classes {seg.class_names} differ from report.classes {names}"
        )
    results, kept, ms = [], [], []
    for image_id, s in enumerate(tqdm(samples, desc=onnx_path.stem, unit="img", disable=None), start=1):
        t = time.perf_counter()
        dets = seg(s.image)
        ms.append((time.perf_counter() - t) * 1e3)
        results += predictions_to_coco(image_id, dets.masks, dets.scores, dets.class_ids)
        if len(kept) < keep_dets:
            kept.append(dets)
    gt = to_coco(samples, seg.class_names)
    pr_conf = rc.pr_conf if str(rc.pr_conf) == "best_f1" else float(rc.pr_conf)
    metrics = evaluate(gt, results, seg.class_names, pr_conf=pr_conf, max_det=int(rc.max_det))
    metrics.update(
        onnx=str(onnx_path),
        name=row_name(seg.card, onnx_path.stem),
        imgsz=list(seg.imgsz),
        ms_per_image=float(np.mean(ms)) if ms else float("nan"),
        card=seg.card,
    )
    return metrics, kept


def _pct(v: float) -> str:
    return "–" if v is None or not np.isfinite(v) else f"{100 * v:.1f}"


def paper_table(rows: list[dict], key: str, title: str) -> str:
    """One Markdown table in the layout of the paper's Tables 1-2: models x classes, then P and R (%)."""
    names = rows[0]["class_names"]
    lines = [
        f"**{title}**",
        "",
        "| Models | " + " | ".join(names) + " | Precision/% | Recall/% |",
        "|---|" + "---:|" * (len(names) + 2),
    ]
    for m in rows:
        cells = [_pct(v) for v in m[key]] + [_pct(m["precision"]), _pct(m["recall"])]
        lines.append(f"| {m['name']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def summary_table(rows: list[dict]) -> str:
    lines = [
        "| Models | mask mAP50/% | mask mAP50-95/% | P/% | R/% | P, R at conf | imgsz (h, w) | ms/img | model |",
        "|---|---:|---:|---:|---:|---:|---|---:|---|",
    ]
    for m in rows:
        lines.append(
            f"| {m['name']} | {_pct(m['map50'])} | {_pct(m['map'])} | {_pct(m['precision'])} | {_pct(m['recall'])} "
            f"| {m['conf']:.3f} | {tuple(m['imgsz'])} | {m['ms_per_image']:.1f} | `{m['onnx']}` |"
        )
    return "\n".join(lines)


def gt_overlay(sample, class_names: list[str]) -> np.ndarray:
    from inference.segmentation_post import draw_detections

    n = len(sample)
    return draw_detections(
        sample.image, sample.boxes, np.ones(n), sample.class_ids, sample.masks, class_names, show_scores=False
    )


def overlay_sheet(samples: list, dets: list, class_names: list[str], conf: float, path: Path) -> Path | None:
    """Rows of (ground truth | prediction >= conf) for the first images, written atomically as PNG."""
    if not dets:
        return None
    rows = []
    for s, d in zip(samples, dets):
        gt, pred = gt_overlay(s, class_names), d.above(conf).draw(s.image, class_names)
        for img, text in (
            (gt, f"ground truth ({len(s)})"),
            (pred, f"prediction >= {conf:.2f} ({len(d.above(conf))})"),
        ):
            cv2.putText(img, text, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 2, cv2.LINE_AA)
        rows.append(np.concatenate([gt, pred], 1))
    width = max(r.shape[1] for r in rows)
    sheet = np.concatenate([np.pad(r, ((0, 0), (0, width - r.shape[1]), (0, 0))) for r in rows], 0)
    tmp = path.with_name(f".{path.stem}.tmp.png")
    cv2.imwrite(str(tmp), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR))
    os.replace(tmp, path)
    return path


def overlay_recording(
    samples: list, dets: list, class_names: list[str], conf: float, path: Path
) -> Path | None:
    """The same images as a rerun recording: RGB, ground-truth and predicted class maps, predicted boxes."""
    if not dets:
        return None
    import rerun as rr

    from inference.segmentation_post import class_colors

    colors = class_colors(len(class_names))
    rec = rr.RecordingStream("pharmagrasp_seg_report")
    tmp = path.with_name(f".{path.stem}.tmp.rrd")
    rec.save(str(tmp))
    info = [
        rr.AnnotationInfo(id=i + 1, label=n, color=tuple(int(v) for v in colors[i]))
        for i, n in enumerate(class_names)
    ]
    rec.log("/", rr.AnnotationContext(info), static=True)
    for k, (s, d) in enumerate(zip(samples, dets)):
        d = d.above(conf)
        rec.set_time("image", sequence=k)
        rec.log("image", rr.Image(s.image))
        for name, masks, cls in (
            ("ground_truth", s.masks, s.class_ids),
            ("prediction", d.masks, d.class_ids),
        ):
            class_map = np.zeros(s.image.shape[:2], np.uint8)
            for m, c in zip(masks, cls):
                class_map[m] = int(c) + 1
            rec.log(f"image/{name}", rr.SegmentationImage(class_map))
        rec.log(
            "image/prediction/boxes",
            rr.Boxes2D(array=d.boxes, array_format=rr.Box2DFormat.XYXY, class_ids=d.class_ids + 1),
        )
    rec.flush()
    rec.disconnect()
    os.replace(tmp, path)
    return path


def write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def render_markdown(rows: list[dict], rc: DictConfig, n_images: int, bad: list, overlay: Path | None) -> str:
    m0 = rows[0]
    pr = (
        "the confidence of maximum class-mean F1"
        if str(rc.pr_conf) == "best_f1"
        else f"confidence {float(rc.pr_conf)}"
    )
    parts = [
        f"# Instance segmentation: {rc.split} split of `{rc.data_root}`",
        "",
        f"{n_images} images, {sum(m0['n_gt'])} instances (per class: "
        + ", ".join(f"{n} {c}" for c, n in zip(m0["class_names"], m0["n_gt"]))
        + ").",
        f"Mask AP: pycocotools COCOeval(iouType='segm') on predictions after NMS with conf {rc.conf}, IoU {rc.iou}, "
        f"max_det {rc.max_det}; mAP50-95 averages IoU 0.50:0.05:0.95. Precision and recall: {pr}, greedy matching "
        "at mask IoU 0.5, mean over the classes with ground truth. Exported ONNX models, onnxruntime "
        f"({rc.threads} threads); ms/img includes pre- and post-processing.",
        "",
        paper_table(rows, "per_class_map50", "Mask mAP50/% per class (layout of the paper's Tables 1-2)"),
        "",
        paper_table(rows, "per_class_map", "Mask mAP50-95/% per class"),
        "",
        "**Overall**",
        "",
        summary_table(rows),
    ]
    if overlay:
        parts += ["", f"![ground truth | prediction]({overlay.name})"]
    if bad:
        parts += ["", f"**{len(bad)} files could not be loaded and were skipped:**", ""]
        parts += [f"- {msg}" for _, msg in bad]
    return "\n".join(parts) + "\n"



def _resolved(rc) -> dict:
    """The report config as plain data; a key whose interpolation needs Hydra's runtime (``auto_generate``'s
    default-set path under the compose API) is written unresolved instead of failing the report."""
    raw = OmegaConf.to_container(rc, resolve=False)
    out = {}
    for key in raw:
        try:
            value = OmegaConf.select(rc, str(key), throw_on_resolution_failure=True)
            out[key] = OmegaConf.to_container(value, resolve=True) if OmegaConf.is_config(value) else value
        except Exception:  # noqa: BLE001 - an unresolvable interpolation is recorded as written
            out[key] = raw[key]
    return out


def run(cfg: DictConfig) -> Path:
    rc = cfg.report
    report_dir = Path(str(cfg.report_dir))
    report_dir.mkdir(parents=True, exist_ok=True)
    models = as_list(cfg.get("checkpoint")) + as_list(rc.get("models"))
    if not models:
        raise ConfigError(
            "no model given: pass checkpoint=outputs/.../checkpoints/best-*.ckpt or checkpoint=models/yolo_easb.onnx "
            "(a list [a,b] gives one table row each)"
        )
    class_names = [str(c) for c in rc.get("classes") or checkpoint_classes(Path(models[0]))]
    samples, bad = load_split(rc, class_names)
    if not samples:
        raise DataError(f"none of the {len(bad)} {rc.split} files loaded:\n" + "\n".join(m for _, m in bad))
    onnx_paths = [
        Path(p).with_suffix(".onnx")
        if Path(p).suffix in (".onnx", ".json")
        else export_checkpoint(Path(p), report_dir / "models", input_hw(rc.imgsz))
        for p in models
    ]
    rows, overlay = [], None
    for i, onnx_path in enumerate(onnx_paths):
        metrics, dets = evaluate_onnx(onnx_path, samples, rc, keep_dets=int(rc.overlays) if i == 0 else 0)
        rows.append(metrics)
        if dets:
            overlay = overlay_sheet(samples, dets, class_names, metrics["conf"], report_dir / "overlays.png")
            overlay_recording(samples, dets, class_names, metrics["conf"], report_dir / "overlays.rrd")
        print(
            f"{metrics['name']}: mask mAP50 {metrics['map50']:.4f}  mAP50-95 {metrics['map']:.4f}  "
            f"P {metrics['precision']:.4f}  R {metrics['recall']:.4f} (conf {metrics['conf']:.3f})  "
            f"{metrics['ms_per_image']:.1f} ms/img"
        )
    md = render_markdown(rows, rc, len(samples), bad, overlay)
    write_atomic(
        report_dir / "metrics.json",
        json.dumps({"report": _resolved(rc), "rows": rows}, indent=2),
    )
    write_atomic(report_dir / "segmentation.md", md)
    print(md)
    return report_dir / "segmentation.md"
