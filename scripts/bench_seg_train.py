"""Training throughput of YOLOv5-seg / YOLO-EASB (img/s), the way the trainer runs it: forward, YOLOv5-seg loss,
backward, SGD step (every batch here), EMA update.

    python scripts/bench_seg_train.py                      # n scale, imgsz 320, batch 8, 2 threads, all 4 variants
    python scripts/bench_seg_train.py --variants yolo_easb --data data/synth/v1   # real augmented batches

Without ``--data`` the batches are synthetic (random image, 8 box-shaped instances per image) so the figure is
the network + loss cost; with ``--data`` a SegDataModule (mosaic + affine + colour) feeds the loop and the
figure includes data loading. Prints img/s per variant with the ``uptime`` load average.

OMP_WAIT_POLICY defaults to PASSIVE here (set before torch is imported): on this shared 2-core machine the
default spin-waiting of torch's OpenMP threads made a 2-thread step ~10x slower under load (measured
09:30 UTC, load ~7: 20 s vs 2 s per batch of 8). Run with OMP_WAIT_POLICY=ACTIVE to compare.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import torch  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from training.ema import ModelEMA  # noqa: E402
from training.losses import YoloSegLoss  # noqa: E402
from training.losses.yolo_af_seg_loss import AnchorFreeSegLoss  # noqa: E402
from training.models.yolo_easb import YoloSeg  # noqa: E402

VARIANTS = {
    "yolov5_seg": ("sppf", "fpn_pan"),
    "+e_a_sppfcspc": ("e_a_sppfcspc", "fpn_pan"),
    "+bifpnc": ("sppf", "bifpnc"),
    "yolo_easb": ("e_a_sppfcspc", "bifpnc"),
}


def synthetic_batch(bs: int, imgsz: int, nc: int, g: torch.Generator):
    images = torch.rand(bs, 3, imgsz, imgsz, generator=g)
    rows, masks = [], []
    m = imgsz // 4
    for b in range(bs):
        for _ in range(8):
            cx, cy = torch.rand(2, generator=g) * 0.7 + 0.15
            w, h = torch.rand(2, generator=g) * 0.15 + 0.08
            rows.append([b, int(torch.randint(nc, (1,), generator=g)), cx, cy, w, h])
            mk = torch.zeros(m, m)
            mk[
                int((cy - h / 2) * m) : int((cy + h / 2) * m), int((cx - w / 2) * m) : int((cx + w / 2) * m)
            ] = 1
            masks.append(mk)
    return images, torch.tensor(rows, dtype=torch.float32), torch.stack(masks)


def batches_from_data(root: str, imgsz: int, bs: int, workers: int):
    from datasets.seg_data import SegDataModule

    dm = SegDataModule(root=root, imgsz=imgsz, batch_size=bs, num_workers=workers)
    dm.setup("fit")
    while True:
        for batch in dm.train_dataloader():
            masks = torch.nn.functional.avg_pool2d(batch["masks"][:, None].float(), 4)[:, 0]
            yield batch["images"], batch["targets"], masks


def bench(variant: str, args) -> float:
    spp, neck = VARIANTS[variant]
    torch.manual_seed(0)
    net = YoloSeg(nc=10, scale=args.scale, spp=spp, neck=neck, head=args.head).train()
    if args.channels_last:
        net = net.to(memory_format=torch.channels_last)
    model = torch.compile(net) if args.compile else net
    if args.head == "anchor":
        loss_fn = YoloSegLoss(net.anchors, net.strides, 10, 32, args.imgsz)
    else:
        loss_fn = AnchorFreeSegLoss(net.strides, 10, 32)
    opt = torch.optim.SGD(net.parameters(), lr=1e-3, momentum=0.937, nesterov=True)
    ema = ModelEMA(net)
    g = torch.Generator().manual_seed(0)
    if args.data:
        source = batches_from_data(args.data, args.imgsz, args.batch, args.workers)
    else:
        fixed = [synthetic_batch(args.batch, args.imgsz, 10, g) for _ in range(2)]
        source = (fixed[i % 2] for i in range(10**9))
    n_params = sum(p.numel() for p in net.parameters()) / 1e6
    def step(images, targets, masks) -> None:
        if args.channels_last:
            images = images.contiguous(memory_format=torch.channels_last)
        loss, _ = loss_fn(*model(images), targets, masks)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        ema.update(net)

    times = []
    for it in range(args.warmup + args.iters):
        batch = next(source)
        t0 = time.perf_counter()
        step(*batch)
        if it >= args.warmup:
            times.append(time.perf_counter() - t0)
    if args.profile:
        from torch.profiler import ProfilerActivity, profile

        with profile(activities=[ProfilerActivity.CPU]) as prof:
            step(*next(source))
        print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=25))
    ips = args.batch * len(times) / sum(times)
    load = os.getloadavg()
    print(
        f"{variant:<15} {args.head:<11} {args.scale}  {n_params:5.2f} M params  imgsz {args.imgsz}  batch {args.batch}  "
        f"threads {torch.get_num_threads()} OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY')}: {ips:6.2f} img/s  (median step {sorted(times)[len(times) // 2]:.3f} s; "
        f"load {load[0]:.2f} {load[1]:.2f} {load[2]:.2f})",
        flush=True,
    )
    return ips


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    p.add_argument("--scale", default="n")
    p.add_argument("--head", default="anchor", choices=["anchor", "anchor_free"])
    p.add_argument("--imgsz", type=int, default=320)
    p.add_argument("--batch", type=int, default=8)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--iters", type=int, default=10)
    p.add_argument("--warmup", type=int, default=2)
    p.add_argument(
        "--data", default=None, help="scene root: time real augmented batches (data loading included)"
    )
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--channels-last", action="store_true", help="NHWC weights and inputs (oneDNN)")
    p.add_argument("--compile", action="store_true", help="torch.compile the network (inductor, C++ on CPU)")
    p.add_argument("--profile", action="store_true", help="print the top ops of one step (torch.profiler)")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    for v in args.variants:
        bench(v, args)


if __name__ == "__main__":
    main()
