"""Latency of deployed instance segmentation: onnxruntime at 640x480, batch 1, 2 threads, post-processing included.

    python scripts/bench_seg_infer.py --model models/yolo_easb.onnx [--image data/synth/v1/scene_000000/rgb.png]
    python scripts/bench_seg_infer.py --fresh n          # untrained n-scale YOLO-EASB exported to a temp folder
    python scripts/bench_seg_infer.py --fresh n --head anchor_free --input 320 320   # the seg_cpu export size

Times ``inference.Segmenter.__call__`` end to end (letterbox + normalise, ONNX forward, NMS, mask assembly in
original pixels) at the prediction thresholds (conf 0.25, IoU 0.45). Target (issue 13): <= 25 ms per 640x480
frame (``--target-ms``). An untrained ``--fresh`` export detects next to nothing, so its post-processing is
near zero: time a trained model for the full figure. Prints
mean / median / p95 per stage and the machine's load (``uptime``) before and after, since the figure is
meaningless without it on a shared machine.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # torch (--fresh export) must not spin on a shared CPU


def uptime() -> str:
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True, check=False).stdout.strip()
    except OSError:
        return "load average: " + ", ".join(f"{v:.2f}" for v in os.getloadavg())


def fresh_model(
    scale: str, spp: str, neck: str, out_dir: Path, head: str = "anchor", input_hw=(480, 640)
) -> Path:
    """Export an untrained network at ``input_hw`` (timing only: its detections are meaningless)."""
    import torch

    from training.segmentation import SegmentationModule

    torch.manual_seed(0)
    module = SegmentationModule(
        net={"scale": scale, "spp": spp, "neck": neck, "head": head}, imgsz=640, export_size=tuple(input_hw)
    )
    card = module.export_onnx(out_dir, f"fresh_{scale}")
    (out_dir / f"fresh_{scale}.json").write_text(json.dumps(card))
    return out_dir / f"fresh_{scale}.onnx"


def test_image(path: str | None) -> np.ndarray:
    if path:
        img = cv2.imread(path, cv2.IMREAD_COLOR)
        if img is None:
            sys.exit(f"error: cannot read --image {path}")
        return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    for candidate in sorted(Path("data/synth").glob("*/scene_*/rgb.png"))[:1]:
        return cv2.cvtColor(cv2.imread(str(candidate)), cv2.COLOR_BGR2RGB)
    rng = np.random.default_rng(0)  # no data: a drawn tray with boxes
    img = np.full((480, 640, 3), (205, 200, 190), np.uint8)
    for _ in range(8):
        x, y = int(rng.integers(0, 540)), int(rng.integers(0, 400))
        cv2.rectangle(img, (x, y), (x + 90, y + 60), tuple(int(v) for v in rng.integers(0, 255, 3)), -1)
    return img


def stats(ms: list[float]) -> str:
    a = np.asarray(ms)
    return f"mean {a.mean():6.1f}  median {np.median(a):6.1f}  p95 {np.percentile(a, 95):6.1f}  (ms)"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", help="exported .onnx (its .json card beside it)")
    ap.add_argument("--fresh", choices=["n", "s"], help="benchmark an untrained export of this scale instead")
    ap.add_argument("--spp", default="e_a_sppfcspc")
    ap.add_argument("--neck", default="bifpnc")
    ap.add_argument("--head", default="anchor", choices=["anchor", "anchor_free"])
    ap.add_argument("--input", type=int, nargs=2, default=[480, 640], metavar=("H", "W"), help="--fresh input")
    ap.add_argument("--target-ms", type=float, default=25.0)
    ap.add_argument(
        "--image", help="RGB image to run on (default: the first synthetic scene, else a drawn one)"
    )
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--iters", type=int, default=100)
    ap.add_argument("--warmup", type=int, default=10)
    ap.add_argument("--conf", type=float, default=0.25)
    ap.add_argument("--iou", type=float, default=0.45)
    ap.add_argument(
        "--spin", action="store_true", help="let onnxruntime worker threads spin-wait (idle machine)"
    )
    args = ap.parse_args()
    from inference.segmenter import Segmenter

    tmp = None
    if args.fresh:
        tmp = tempfile.TemporaryDirectory()
        model = fresh_model(args.fresh, args.spp, args.neck, Path(tmp.name), args.head, args.input)
    elif args.model:
        model = Path(args.model)
    else:
        sys.exit("error: pass --model models/<name>.onnx or --fresh n")
    rgb = test_image(args.image)
    if rgb.shape[:2] != (480, 640):
        rgb = cv2.resize(rgb, (640, 480), interpolation=cv2.INTER_AREA)
    seg = Segmenter.from_card(model, conf=args.conf, iou=args.iou, threads=args.threads, spin=args.spin)
    print(
        f"model {model}  input {seg.imgsz}  image {rgb.shape[1]}x{rgb.shape[0]}  threads {args.threads}"
        f"  spin {args.spin}"
    )
    print(f"load before: {uptime()}")
    for _ in range(args.warmup):
        seg(rgb)
    total, stages, n_det = [], {"pre": [], "onnx": [], "post": []}, []
    for _ in range(args.iters):
        t = time.perf_counter()
        dets = seg(rgb)
        total.append((time.perf_counter() - t) * 1e3)
        for k in stages:
            stages[k].append(dets.timings_ms[k])
        n_det.append(len(dets))
    print(f"load after : {uptime()}")
    for k, v in stages.items():
        print(f"  {k:<5}: {stats(v)}")
    print(f"  total: {stats(total)}   detections/image {np.mean(n_det):.1f}")
    verdict = "met" if np.median(total) <= args.target_ms else "NOT met"
    print(f"target <= {args.target_ms:g} ms (post included): {verdict} at median {np.median(total):.1f} ms")
    if tmp:
        tmp.cleanup()


if __name__ == "__main__":
    main()
