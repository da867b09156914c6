"""Load-independent cost of the segmentation networks: parameters and forward GFLOPs per image.

    python scripts/bench_seg_cost.py                          # 4 variants x 2 heads at imgsz 320
    python scripts/bench_seg_cost.py --imgsz 320 384 416 --variants yolo_easb

Counted with ``torch.utils.flop_counter.FlopCounterMode`` (a multiply-add = 2 FLOPs) on one square input in
eval mode (decode included), so the figures do not depend on how busy the machine is, unlike img/s or ms.
Training costs ~3x the forward (forward + backward).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch
from torch.utils.flop_counter import FlopCounterMode

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from training.models.yolo_easb import YoloSeg  # noqa: E402

VARIANTS = {
    "yolov5_seg": ("sppf", "fpn_pan"),
    "+e_a_sppfcspc": ("e_a_sppfcspc", "fpn_pan"),
    "+bifpnc": ("sppf", "bifpnc"),
    "yolo_easb": ("e_a_sppfcspc", "bifpnc"),
}


def gflops(net: torch.nn.Module, imgsz: int) -> float:
    counter = FlopCounterMode(display=False)
    with torch.no_grad(), counter:
        net(torch.zeros(1, 3, imgsz, imgsz))
    return counter.get_total_flops() / 1e9


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    p.add_argument("--heads", nargs="+", default=["anchor", "anchor_free"], choices=["anchor", "anchor_free"])
    p.add_argument("--imgsz", type=int, nargs="+", default=[320])
    p.add_argument("--scale", default="n")
    args = p.parse_args()
    print(f"{'variant':<15} {'head':<12} {'imgsz':>5} {'params (M)':>10} {'GFLOPs':>8}")
    for v in args.variants:
        spp, neck = VARIANTS[v]
        for head in args.heads:
            net = YoloSeg(nc=10, scale=args.scale, spp=spp, neck=neck, head=head).eval()
            params = sum(x.numel() for x in net.parameters()) / 1e6
            for s in args.imgsz:
                print(f"{v:<15} {head:<12} {s:>5} {params:>10.2f} {gflops(net, s):>8.2f}", flush=True)


if __name__ == "__main__":
    main()
