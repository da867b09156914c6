"""Callbacks shared by every training pipeline: curves PNG from ``metrics.csv`` and an end-of-run summary."""

from __future__ import annotations

import csv
import math
import time
from pathlib import Path

from lightning.pytorch.callbacks import Callback
from lightning.pytorch.utilities import rank_zero_info


def plot_metrics_csv(csv_path: Path, png_path: Path) -> Path | None:
    """Plot every numeric column of a Lightning ``metrics.csv`` against step/epoch (ultralytics' results.png)."""
    if not csv_path.exists():
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(csv_path) as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return None
    keys = [k for k in rows[0] if k not in ("step", "epoch") and not k.startswith("lr-")]
    series = {}
    for k in keys:
        pts = [(float(r["step"] or 0), float(r[k])) for r in rows if r.get(k) not in (None, "")]
        if pts:
            series[k] = pts
    if not series:
        return None
    n = len(series)
    cols = min(4, n)
    nrows = math.ceil(n / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(4 * cols, 3 * nrows), squeeze=False)
    for ax, (k, pts) in zip(axes.flat, series.items()):
        xs, ys = zip(*pts)
        ax.plot(xs, ys, marker="." if len(xs) < 50 else None)
        ax.set_title(k, fontsize=9)
        ax.set_xlabel("step", fontsize=8)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(png_path, dpi=100)
    plt.close(fig)
    return png_path


def _batch_len(batch) -> int:
    """Samples in a batch: the first tensor of a dict (``images`` preferred) or of a tuple/list."""
    if isinstance(batch, dict):
        first = batch.get("images", next((v for v in batch.values() if hasattr(v, "shape")), None))
    elif isinstance(batch, (list, tuple)) and batch:
        first = batch[0]
    else:
        first = batch
    return int(first.shape[0]) if hasattr(first, "shape") else 0


class RunSummary(Callback):
    """At the end of fit: write ``results.png`` from ``metrics.csv`` and print where everything is.

    Also measures training throughput: images per second of the training batches, data loading included and
    validation excluded, logged per epoch as ``train/img_per_s`` and printed for the whole run.
    """

    def __init__(self, output_dir: str, monitor: str | None = None, mode: str = "max"):
        self.output_dir = Path(output_dir)
        self.monitor = monitor
        self.mode = mode
        self.images = self.seconds = 0.0
        self._epoch_images = self._epoch_seconds = 0.0
        self._t = None

    def on_train_epoch_start(self, trainer, pl_module) -> None:
        self._t = time.perf_counter()
        self._epoch_images = self._epoch_seconds = 0.0

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx) -> None:
        now = time.perf_counter()
        if self._t is not None and trainer.current_epoch + batch_idx > 0:  # the first batch carries warm-up
            self._epoch_images += _batch_len(batch)
            self._epoch_seconds += now - self._t
        self._t = now

    def on_train_epoch_end(self, trainer, pl_module) -> None:
        self.images += self._epoch_images
        self.seconds += self._epoch_seconds
        if self._epoch_seconds > 0:
            pl_module.log("train/img_per_s", self._epoch_images / self._epoch_seconds, on_epoch=True)

    def on_fit_end(self, trainer, pl_module) -> None:
        if trainer.global_rank != 0 or trainer.sanity_checking:
            return
        png = plot_metrics_csv(self.output_dir / "metrics.csv", self.output_dir / "results.png")
        ckpt = trainer.checkpoint_callback
        best = getattr(ckpt, "best_model_path", "") if ckpt else ""
        score = getattr(ckpt, "best_model_score", None) if ckpt else None
        lines = [
            "",
            "=" * 72,
            f"run folder     : {self.output_dir}",
            f"epochs, steps  : {trainer.current_epoch}, {trainer.global_step}",
        ]
        if self.seconds > 0:
            lines.append(
                f"train speed    : {self.images / self.seconds:.2f} img/s ({int(self.images)} images, "
                f"data loading included, validation excluded)"
            )
        if self.monitor:
            lines.append(f"best {self.monitor:<9}: {float(score):.4f}" if score is not None else f"best {self.monitor}: n/a")
        lines += [
            f"best checkpoint: {best or 'n/a'}",
            f"metrics        : {self.output_dir / 'metrics.csv'}",
            f"curves         : {png or 'n/a'}",
            f"rerun          : {self.output_dir / 'run.rrd'}",
            "=" * 72,
        ]
        print("\n".join(lines))


class CloseMosaic(Callback):
    """Turn mosaic off for the last ``last_fraction`` of training (ultralytics' ``close_mosaic``, 10 of its
    default 100 epochs), so the final epochs see whole single scenes as validation and deployment do.

    "Last fraction" is measured with the module's ``progress(epoch)`` when it has one (epochs or the
    ``max_time`` budget, whichever is further along), else by epochs. 0 disables it.
    """

    def __init__(self, last_fraction: float = 0.1):
        self.last_fraction = float(last_fraction)
        self.closed = False

    def on_train_epoch_start(self, trainer, pl_module) -> None:
        if self.closed or self.last_fraction <= 0:
            return
        dm = getattr(trainer, "datamodule", None)
        if dm is None or not hasattr(dm, "close_mosaic"):
            return
        epoch = trainer.current_epoch
        if hasattr(pl_module, "progress"):
            done = pl_module.progress(epoch)
        else:
            done = epoch / max(int(trainer.max_epochs or 1), 1)
        if done >= 1.0 - self.last_fraction:
            self.closed = True
            if dm.close_mosaic():
                rank_zero_info(f"close_mosaic: mosaic off from epoch {epoch} ({done:.0%} of the run done)")
