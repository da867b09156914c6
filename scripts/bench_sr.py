"""Runtime of the SR networks in onnxruntime: ms per LR frame (default 320x240 -> 640x480), N threads.

    python scripts/bench_sr.py [--models models/srcnn.onnx models/srcnn_original.onnx] [--threads 2] [--repeats 50]

Without --models it exports untrained networks of the default configs (runtime does not depend on the weights):
the improved SRCNN in Y and RGB mode and the original SRCNN in Y mode. Prints the median and p90 of the ONNX
session alone and of the whole RGB -> RGB SuperResolver call, and the process CPU time per call (all threads:
less sensitive to other jobs on a shared machine), with the `uptime` load before and after.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from inference.super_resolution import SuperResolver  # noqa: E402


def _export_defaults(out: Path) -> list[Path]:
    from omegaconf import OmegaConf

    from training.super_resolution import SuperResolutionModule

    nets = {
        "srcnn_y": ("training.models.srcnn.ImprovedSRCNN", "y", {"d": 56, "s": 12, "m": 4}),
        "srcnn_rgb": ("training.models.srcnn.ImprovedSRCNN", "rgb", {"d": 56, "s": 12, "m": 4}),
        "srcnn_original_y": ("training.models.srcnn.OriginalSRCNN", "y", {"n1": 64, "n2": 32}),
    }
    paths = []
    for name, (target, channels, kw) in nets.items():
        module = SuperResolutionModule(OmegaConf.create({"_target_": target, **kw}), channels=channels).eval()
        (out / f"{name}.json").write_text(json.dumps(module.export_onnx(out, name)))
        paths.append(out / f"{name}.onnx")
    return paths


def _times(fn, repeats: int) -> tuple[float, float, float]:
    """Median and p90 wall ms, and the mean process CPU ms (all threads) per call."""
    for _ in range(5):
        fn()
    ts = []
    c0 = time.process_time()
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append((time.perf_counter() - t0) * 1000)
    cpu = (time.process_time() - c0) * 1000 / repeats
    return float(np.median(ts)), float(np.percentile(ts, 90)), cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--models", nargs="*", type=Path)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=50)
    ap.add_argument("--size", type=int, nargs=2, default=(320, 240), metavar=("W", "H"))
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        models = args.models or _export_defaults(Path(tmp))
        w, h = args.size
        rgb = (np.random.default_rng(0).random((h, w, 3)) * 255).astype(np.uint8)
        print(f"load before: {subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip()}")
        print(
            f"{'model':<22} {'ch':>3} {'out':>9} {'net med':>8} {'net p90':>8} {'net cpu':>8} "
            f"{'frame med':>10} {'frame p90':>10} {'frame cpu':>10}  (ms)"
        )
        for path in models:
            sr = SuperResolver(path, threads=args.threads)
            x = np.random.default_rng(0).random((1, 1 if sr.channels == "y" else 3, h, w), dtype=np.float32)
            net = _times(lambda sr=sr, x=x: sr.run_network(x), args.repeats)
            frame = _times(lambda sr=sr: sr(rgb), args.repeats)
            out = f"{w * sr.scale}x{h * sr.scale}"
            print(
                f"{path.stem:<22} {sr.channels:>3} {out:>9} {net[0]:8.2f} {net[1]:8.2f} {net[2]:8.2f} "
                f"{frame[0]:10.2f} {frame[1]:10.2f} {frame[2]:10.2f}"
            )
        print(f"load after : {subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip()}")
        print(f"onnxruntime intra-op threads: {args.threads}, {args.repeats} runs after 5 warm-up runs")
        print(
            "cpu = process CPU time per call summed over threads: on an idle machine the wall time is about"
        )
        print(
            "cpu / threads; on a shared, overloaded machine the wall time is inflated by the load, the cpu is not"
        )


if __name__ == "__main__":
    main()
