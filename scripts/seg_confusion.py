"""Which drug does the segmenter take each drug for? A class confusion matrix of an exported YOLO-EASB model.

Every ground-truth instance of a LabelMe split is matched to the detection (score >= --conf) whose mask overlaps it
most; an overlap below --iou counts as "missed". The rows are the true classes, the columns the predicted ones.
mAP50 says how good a class is; this says what it is mistaken for (issue 13: the two small cylinders, Niu and VE,
were mostly taken for each other).

    python scripts/seg_confusion.py weights/yolo_easb.onnx data/synth/v2 --split test --png confusion.png
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def confusion(segmenter, samples, conf: float = 0.25, iou: float = 0.5) -> np.ndarray:
    """(n_classes, n_classes + 1) counts: [true class, predicted class], the last column "missed"."""
    names = segmenter.class_names
    n = len(names)
    counts = np.zeros((n, n + 1), np.int64)
    for sample in samples:
        det = segmenter(sample.image).above(conf)
        for mask, true_id in zip(sample.masks, sample.class_ids):
            if len(det) == 0:
                counts[true_id, n] += 1
                continue
            inter = (det.masks & mask).sum((1, 2))
            union = (det.masks | mask).sum((1, 2))
            overlap = inter / np.maximum(union, 1)
            best = int(overlap.argmax())
            counts[true_id, int(det.class_ids[best]) if overlap[best] >= iou else n] += 1
    return counts


def table(counts: np.ndarray, names: list[str]) -> str:
    head = "| true \\ predicted | " + " | ".join(names) + " | missed | right |"
    lines = [head, "|" + "---|" * (len(names) + 3)]
    for i, name in enumerate(names):
        row = counts[i]
        right = row[i] / max(row.sum(), 1)
        cells = " | ".join(f"**{v}**" if j == i else (str(v) if v else "") for j, v in enumerate(row))
        lines.append(f"| {name} | {cells} | {right:.1%} |")
    return "\n".join(lines)


def plot(counts: np.ndarray, names: list[str], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    share = counts / np.maximum(counts.sum(1, keepdims=True), 1)
    fig, ax = plt.subplots(figsize=(7, 6))
    ax.imshow(share, cmap="Blues", vmin=0, vmax=1)
    ax.set_xticks(range(len(names) + 1), [*names, "missed"], rotation=45)
    ax.set_yticks(range(len(names)), names)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    ax.set_title(title)
    for (i, j), v in np.ndenumerate(counts):
        if v:
            ax.text(j, i, str(v), ha="center", va="center", color="white" if share[i, j] > 0.5 else "black")
    fig.tight_layout()
    tmp = path.with_name(path.name + ".tmp.png")
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    tmp.replace(path)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("model", help="the exported .onnx (its card beside it)")
    p.add_argument("root", help="a LabelMe data folder with splits/<split>.txt (e.g. data/synth/v2)")
    p.add_argument("--split", default="test")
    p.add_argument("--limit", type=int, default=None, help="only the first N scenes")
    p.add_argument("--conf", type=float, default=0.25)
    p.add_argument("--iou", type=float, default=0.5)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--png", type=Path, default=None, help="also draw the matrix here")
    args = p.parse_args(argv)

    from tqdm import tqdm

    from datasets.errors import DataError
    from datasets.labelme import load_labelme
    from inference.segmenter import Segmenter

    root = Path(args.root)
    split_file = root / "splits" / f"{args.split}.txt"
    if not split_file.is_file():
        raise SystemExit(f"{split_file} not found: --split must name a file in {root}/splits/")
    seg = Segmenter.from_card(args.model, threads=args.threads)
    ids = [s.strip() for s in split_file.read_text().splitlines() if s.strip()][: args.limit]
    bad = []

    def samples():  # one scene in memory at a time; the bar covers loading and inference
        for sid in tqdm(ids, desc=f"{args.split} scenes"):
            try:
                yield load_labelme(root / sid / f"{sid}.json", class_map=seg.class_names)
            except (DataError, OSError) as exc:
                bad.append(f"{sid}: {exc}")

    counts = confusion(seg, samples(), args.conf, args.iou)
    n_read = len(ids) - len(bad)
    print(f"{args.model} on {root} {args.split} ({n_read} scenes, conf {args.conf}, mask IoU {args.iou})\n")
    print(table(counts, seg.class_names))
    if bad:
        print(f"\n{len(bad)} scenes not read:\n  " + "\n  ".join(bad))
    if args.png:
        plot(counts, seg.class_names, args.png, f"{Path(args.model).name}: {args.split} ({n_read} scenes)")
        print(f"\nwrote {args.png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
