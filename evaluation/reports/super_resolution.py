"""``python -m evaluation report=super_resolution checkpoint=... [report.original=...] [report.segmenter=...]``

Bicubic vs the original SRCNN vs the improved SRCNN on the test split, all through what is deployed (the ONNX
model in ``inference.super_resolution.SuperResolver``): PSNR / SSIM on Y with a border crop of ``scale`` pixels
(``evaluation.sr_metrics``, skimage), runtime per 320x240 -> 640x480 frame in onnxruntime (``report.threads``
threads), a Markdown table, a crop figure and ``metrics.json`` in ``cfg.report_dir``.

A model is an ``.onnx`` (card beside it) or a ``.ckpt`` (exported into ``report_dir/models`` first).
Optional: with ``report.segmenter=models/yolo_easb.onnx`` the downstream mask mAP50 of the segmenter on the LR
image upscaled bicubically vs by each SR model (and on the true HR image for reference). With
``report.natural.enabled=true`` also natural photographs under the generator's degradation and a clean x k downscale
(``evaluation.reports.sr_natural``), and the targets: beat bicubic under both, keep ``report.synthetic_target_db``
on the synthetic split.
"""

from __future__ import annotations

import json
import os
import subprocess
import time
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from datasets.errors import ConfigError
from datasets.sr_data import SRDataModule, read_split
from evaluation.sr_metrics import QualityAccumulator, psnr_ssim_y
from inference.super_resolution import SuperResolver

TARGET_GAIN_DB, TARGET_MS = 1.5, 15.0


def _load(path: str | None, label: str, out_dir: Path, threads: int) -> SuperResolver | None:
    if not path:
        return None
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"report.{label}={path} does not exist; pass an exported .onnx or a training .ckpt")
    if path.suffix == ".ckpt":
        from training.export import export

        path = export(path, out_dir / "models", name=label)
    return SuperResolver(path, threads=threads)


def _uptime() -> str:
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True, timeout=5).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "uptime unavailable"


def _median_ms(fn, repeats: int, warmup: int = 3) -> tuple[float, float]:
    """Median wall ms per call, and mean process CPU ms per call (summed over threads)."""
    for _ in range(warmup):
        fn()
    times = []
    c0 = time.process_time()
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1000)
    return float(np.median(times)), (time.process_time() - c0) * 1000 / repeats


def time_methods(methods: dict, lr: np.ndarray, scale: int, repeats: int) -> dict[str, dict[str, float]]:
    """Median ms per frame: the ONNX network alone, and the full RGB -> RGB call (Y/CbCr handling included)."""
    h, w = lr.shape[:2]
    nan = (float("nan"), float("nan"))
    frame = _median_ms(lambda: cv2.resize(lr, (w * scale, h * scale), interpolation=cv2.INTER_CUBIC), repeats)
    timings = {"bicubic": (nan, frame)}
    for name, resolver in methods.items():
        c = 1 if resolver.channels == "y" else 3
        x = np.random.default_rng(0).random((1, c, h, w), dtype=np.float32)
        network = _median_ms(lambda r=resolver, x=x: r.run_network(x), repeats)
        timings[name] = (network, _median_ms(lambda r=resolver: r(lr), repeats))
    return {
        name: {"network_ms": n[0], "network_cpu_ms": n[1], "frame_ms": f[0], "frame_cpu_ms": f[1]}
        for name, (n, f) in timings.items()
    }


def _busiest_crop(hr: np.ndarray, size: int) -> tuple[int, int]:
    """Top-left (y, x) of the ``size`` crop with the most edge energy (where SR differences show)."""
    edges = np.abs(cv2.Laplacian(cv2.cvtColor(hr, cv2.COLOR_RGB2GRAY).astype(np.float32), cv2.CV_32F))
    energy = cv2.boxFilter(edges, -1, (size, size), normalize=True)
    half = size // 2
    valid = energy[half : hr.shape[0] - half, half : hr.shape[1] - half]
    if valid.size == 0:
        return 0, 0
    y, x = np.unravel_index(int(np.argmax(valid)), valid.shape)
    return int(y), int(x)


def crop_figure(rows: list[dict], scale: int, size: int, path: Path) -> Path:
    """One row per image: LR (nearest) | bicubic | each SR model | HR, crops with per-image PSNR-Y in the titles."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(rows[0]["outputs"])
    cols = ["LR (nearest)"] + names + ["HR"]
    fig, axes = plt.subplots(len(rows), len(cols), figsize=(2.6 * len(cols), 2.8 * len(rows)), squeeze=False)
    for r, row in enumerate(rows):
        hr = row["hr"]
        size_ = min(size, *hr.shape[:2])
        y, x = _busiest_crop(hr, size_)
        lr_up = cv2.resize(row["lr"], (hr.shape[1], hr.shape[0]), interpolation=cv2.INTER_NEAREST)
        tiles = [("LR (nearest)", lr_up)] + list(row["outputs"].items()) + [("HR", hr)]
        for c, (name, img) in enumerate(tiles):
            ax = axes[r, c]
            ax.imshow(img[y : y + size_, x : x + size_], interpolation="nearest")
            title = name
            if name in row["outputs"]:
                title += f"\n{psnr_ssim_y(img, hr, scale)[0]:.2f} dB (whole image)"
            ax.set_title(title, fontsize=8)
            ax.axis("off")
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)
    return path


def segmentation_section(rc, methods: dict, scale: int) -> list[str]:
    """Mask mAP50 of the segmenter on bicubic- vs SR-upscaled LR test images (and on HR); Markdown lines."""
    head = ["## Downstream: segmentation mask mAP50 on upscaled LR input", ""]
    if not rc.get("segmenter"):
        return head + [
            "Not run: no segmentation model was given. Pass `report.segmenter=models/yolo_easb.onnx` (an exported "
            "YOLO-EASB / YOLOv5-seg with its card) to measure the mAP50 of LR -> bicubic vs LR -> SR.",
            "",
        ]
    if rc.source != "pairs":
        return head + [
            "Not run: the downstream mAP needs the LabelMe labels of the synthetic scenes (source=pairs).",
            "",
        ]
    from datasets.coco import predictions_to_coco, to_coco
    from datasets.labelme import load_labelme
    from evaluation.coco_eval import coco_mask_ap
    from inference.segmentation_post import VAL_CONF, VAL_IOU
    from inference.segmenter import Segmenter

    seg = Segmenter.from_card(rc.segmenter, conf=VAL_CONF, iou=VAL_IOU, threads=int(rc.threads))
    scenes = read_split(Path(rc.data_root), rc.split)[: rc.get("max_images") or None]
    samples, inputs = [], []
    for scene in scenes:
        samples.append(
            load_labelme(scene / f"{scene.name}.json", class_map=seg.class_names, load_image=False)
        )
        inputs.append(
            (
                cv2.cvtColor(cv2.imread(str(scene / "rgb_lr.png")), cv2.COLOR_BGR2RGB),
                cv2.cvtColor(cv2.imread(str(scene / "rgb.png")), cv2.COLOR_BGR2RGB),
            )
        )
    gt = to_coco(samples, seg.class_names)
    upscalers = {
        "bicubic": lambda lr: cv2.resize(lr, None, fx=scale, fy=scale, interpolation=cv2.INTER_CUBIC)
    }
    upscalers.update({name: r for name, r in methods.items()})
    upscalers["HR (reference)"] = None
    lines = head + ["| input to the segmenter | mask mAP50 | mask mAP50-95 |", "| --- | ---: | ---: |"]
    for name, up in upscalers.items():
        results = []
        for image_id, (lr, hr) in enumerate(tqdm(inputs, desc=f"segment {name}", leave=False), start=1):
            det = seg(hr if up is None else up(lr))
            results += predictions_to_coco(image_id, det.masks, det.scores, det.class_ids)
        ap = coco_mask_ap(gt, results, seg.class_names)
        lines.append(f"| {name} | {ap['map50']:.3f} | {ap['map']:.3f} |")
    return lines + [
        "",
        f"Segmenter: `{rc.segmenter}`, {len(inputs)} test scenes, conf {VAL_CONF}, NMS IoU {VAL_IOU}.",
        "",
    ]


def run(cfg) -> Path:
    rc = cfg.report
    out_dir = Path(cfg.report_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    improved_path = rc.get("improved") or cfg.get("checkpoint")
    if not improved_path and not rc.get("original"):
        raise ConfigError(
            "give a model: checkpoint=... (or report.improved=...) and/or report.original=... (.onnx or .ckpt)"
        )
    threads = int(rc.threads)
    methods = {}
    for label, path in (("Original SRCNN", rc.get("original")), ("Improved SRCNN", improved_path)):
        resolver = _load(
            path, "srcnn_original" if label.startswith("Original") else "srcnn", out_dir, threads
        )
        if resolver is not None:
            methods[label] = resolver
    scales = {r.scale for r in methods.values()}
    if len(scales) != 1:
        raise ConfigError(
            f"the SR models have different scales {sorted(scales)}; compare models of one scale"
        )
    scale = scales.pop()

    dm = SRDataModule(rc.data_root, source=rc.source, scale=scale, seed=int(cfg.seed))
    pairs = dm.load_split(rc.split)[: rc.get("max_images") or None]
    quality = {"Bicubic": QualityAccumulator(), **{name: QualityAccumulator() for name in methods}}
    figure_rows = []
    for i, (lr, hr) in enumerate(tqdm(pairs, desc=f"SR on {rc.split}")):
        outputs = {"Bicubic": cv2.resize(lr, (hr.shape[1], hr.shape[0]), interpolation=cv2.INTER_CUBIC)}
        outputs.update({name: resolver(lr) for name, resolver in methods.items()})
        for name, img in outputs.items():
            quality[name].add(img, hr, border=scale)
        if i < int(rc.figure_images):
            figure_rows.append({"lr": lr, "hr": hr, "outputs": outputs})
    summary = {name: acc.summary() for name, acc in quality.items()}

    lr_w, lr_h = (int(v) for v in rc.runtime_lr_size)
    frame = pairs[0][0] if pairs[0][0].shape[:2] == (lr_h, lr_w) else cv2.resize(pairs[0][0], (lr_w, lr_h))
    load_before = _uptime()
    timing = time_methods(methods, frame, scale, int(rc.runtime_repeats))
    timing["Bicubic"] = timing.pop("bicubic")
    load_after = _uptime()

    figure = crop_figure(figure_rows, scale, int(rc.crop_size), out_dir / "sr_crops.png")
    base = summary["Bicubic"]["psnr"]
    lines = [
        f"# Super-resolution x{scale}: bicubic vs original SRCNN vs improved SRCNN",
        "",
        f"Data: `{rc.data_root}` split `{rc.split}` ({len(pairs)} images, source `{rc.source}`). "
        f"PSNR / SSIM on Y (BT.601 studio range), border crop {scale} px, skimage.metrics; mean over images.",
        "",
        f"| method | params | PSNR-Y (dB) | gain vs bicubic (dB) | SSIM-Y | network ms | frame ms ({lr_w}x{lr_h} -> "
        f"{lr_w * scale}x{lr_h * scale}) | frame CPU ms |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for name, s in summary.items():
        params = methods[name].card.get("parameters", "") if name in methods else 0
        t = timing[name]
        net_ms = "-" if np.isnan(t["network_ms"]) else f"{t['network_ms']:.2f}"
        lines.append(
            f"| {name} | {params} | {s['psnr']:.2f} | {s['psnr'] - base:+.2f} | {s['ssim']:.4f} | {net_ms} | "
            f"{t['frame_ms']:.2f} | {t['frame_cpu_ms']:.2f} |"
        )
    lines += [
        "",
        f"Runtime: onnxruntime CPU, {threads} intra-op threads, median of {rc.runtime_repeats} runs; *network* is the "
        "ONNX session alone, *frame* is the whole RGB uint8 -> RGB uint8 call (Y extraction, chroma bicubic); "
        "*frame CPU* is the process CPU time per frame summed over threads (on an idle machine wall ~ CPU / threads; "
        "on a shared machine the wall time grows with the load, the CPU time much less).",
        f"Load before timing: `{load_before}`; after: `{load_after}`.",
        "",
        "## Models",
        "",
    ]
    for name, r in methods.items():
        c = r.card
        lines.append(
            f"- **{name}**: `{r.model_path}`; {c.get('architecture')} {c.get('net')}, channels `{c.get('channels')}`, "
            f"data `{c.get('data_version')}`, card metrics {c.get('metrics')}"
        )
    lines += ["", "## Targets", ""]
    checks = []
    if "Improved SRCNN" in summary:
        gain = summary["Improved SRCNN"]["psnr"] - base
        ms = timing["Improved SRCNN"]["frame_ms"]
        idle = timing["Improved SRCNN"]["frame_cpu_ms"] / threads
        checks.append(
            f"- improved >= {TARGET_GAIN_DB} dB over bicubic: {gain:+.2f} dB -> "
            f"{'met' if gain >= TARGET_GAIN_DB else 'NOT met'}"
        )
        checks.append(
            f"- improved <= {TARGET_MS} ms per frame ({threads} threads): {ms:.2f} ms wall -> "
            f"{'met' if ms <= TARGET_MS else 'NOT met'} (CPU time / threads = {idle:.2f} ms; load `{load_before}`)"
        )
        if "Original SRCNN" in summary:
            d_psnr = summary["Improved SRCNN"]["psnr"] - summary["Original SRCNN"]["psnr"]
            speed = timing["Original SRCNN"]["frame_cpu_ms"] / max(
                timing["Improved SRCNN"]["frame_cpu_ms"], 1e-9
            )
            checks.append(
                f"- improved above the original SRCNN: {d_psnr:+.2f} dB -> {'met' if d_psnr > 0 else 'NOT met'}"
            )
            checks.append(
                f"- improved faster than the original SRCNN: {speed:.2f}x less CPU per frame -> "
                f"{'met' if speed > 1 else 'NOT met'}"
            )
    natural = None
    natural_cfg = rc.get("natural") or {}
    if natural_cfg.get("enabled"):
        from omegaconf import OmegaConf

        from evaluation.reports.sr_natural import load_photos, natural_checks, natural_section, score_photos

        photos = load_photos(natural_cfg.get("images"), natural_cfg.get("folder"))
        degradations = OmegaConf.to_container(natural_cfg.degradations, resolve=True)
        natural = score_photos(methods, photos, degradations, scale, seed=int(cfg.seed))
        if "Improved SRCNN" in summary:
            gain = summary["Improved SRCNN"]["psnr"] - base
            floor = float(rc.get("synthetic_target_db", 3.0))
            checks.append(
                f"- improved keeps >= {floor} dB over bicubic on the synthetic {rc.split} split: {gain:+.2f} dB -> "
                f"{'met' if gain >= floor else 'NOT met'}"
            )
        checks += natural_checks(natural)
    lines += checks or ["- (the improved model was not given)"]
    lines += ["", f"![crops]({figure.name})", ""]
    if natural is not None:
        lines += natural_section(natural, [n for n, _ in photos])
    lines += segmentation_section(rc, methods, scale)

    metrics = {
        "quality": summary,
        "timing_ms": timing,
        "scale": scale,
        "split": rc.split,
        "n_images": len(pairs),
        "load": [load_before, load_after],
        "natural": natural,
    }
    for name, text in (
        ("metrics.json", json.dumps(metrics, indent=2)),
        ("report.md", "\n".join(lines) + "\n"),
    ):
        tmp = out_dir / f".{name}.tmp"
        tmp.write_text(text)
        os.replace(tmp, out_dir / name)
    print("\n".join(lines[: 6 + len(summary)] + [""] + checks))
    if natural is not None:
        for dname, r in natural.items():
            print(
                f"natural photos, {dname}: "
                + "; ".join(
                    f"{m} {s['psnr_gain']:+.2f} dB / SSIM {s['ssim_gain']:+.4f} ({s['worse']} of {r['n']} worse)"
                    for m, s in r["methods"].items()
                    if m != "Bicubic"
                )
            )
    return out_dir / "report.md"
