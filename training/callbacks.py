"""Callbacks shared by every training pipeline: the final-state checkpoint, curves PNG from ``metrics.csv``
and an end-of-run summary."""

from __future__ import annotations

import csv
import math
import time
from pathlib import Path

from lightning.pytorch.callbacks import Callback, ModelCheckpoint
from lightning.pytorch.trainer.states import TrainerFn
from lightning.pytorch.utilities import rank_zero_info


class FinalStateCheckpoint(ModelCheckpoint):
    """``ModelCheckpoint`` whose ``last.ckpt`` is always the final state, validated, whatever ends the fit.

    Lightning 2.6's ``ModelCheckpoint(save_last=True)`` writes ``last.ckpt`` only when a top-k checkpoint was
    written at the same step, and a fit that ends between validation epochs (``max_time``, ``max_steps``,
    ``max_epochs`` not a multiple of ``check_val_every_n_epoch``, Ctrl-C) is never validated at its end: the
    final weights were neither scored nor kept. This subclass

    - saves on validation end only (never on train-epoch end with a stale score), and writes ``last.ckpt``
      after every validation, improved or not;
    - at ``on_train_end`` (timer, max_epochs/max_steps, early stopping) and on a ``KeyboardInterrupt``, runs
      one more validation of the final weights if the last optimizer step was not validated (the logger gets
      its row, top-k ranks it, early stopping and the module see it), then writes ``last.ckpt``;
    - with ``last_every_epoch`` (default), also writes ``last.ckpt`` at every training-epoch end, a resume point
      between validations: a killed run (SIGKILL, a lost machine) loses at most one epoch, not
      ``check_val_every_n_epoch`` of them, and resumes at an epoch boundary (no "resuming mid-epoch"
      warning). The fit's end still validates and writes the final state over it.

    Other exceptions are re-raised untouched (the state may be broken). Everything else (``monitor``, ``mode``,
    ``save_top_k``, ``filename``, ...) is ``ModelCheckpoint``'s.
    """

    def __init__(self, *args, final_validation: bool = True, last_every_epoch: bool = True, **kwargs):
        kwargs["save_on_train_epoch_end"] = False
        super().__init__(*args, **kwargs)
        self.final_validation = bool(final_validation)
        self.last_every_epoch = bool(last_every_epoch)
        self._validated_step = -1
        self._last_saved_step = -1

    def on_validation_end(self, trainer, pl_module) -> None:
        if trainer.sanity_checking or trainer.state.fn != TrainerFn.FITTING:
            return
        super().on_validation_end(trainer, pl_module)  # top-k (+ last when top-k saved)
        self._validated_step = trainer.global_step
        if self.save_last and self._last_saved_step != trainer.global_step and not trainer.fast_dev_run:
            self._save_last_checkpoint(trainer, self._monitor_candidates(trainer))

    def on_train_epoch_end(self, trainer, pl_module) -> None:
        super().on_train_epoch_end(trainer, pl_module)  # saves nothing: save_on_train_epoch_end is False
        if not (self.save_last and self.last_every_epoch) or trainer.fast_dev_run or trainer.sanity_checking:
            return
        # A resume point only: it leaves the step marks alone, so a validation at this same step (the fit's
        # final one) still ranks top-k and writes last.ckpt again.
        marks = self._last_global_step_saved, self._last_checkpoint_saved
        ModelCheckpoint._save_last_checkpoint(self, trainer, self._monitor_candidates(trainer))  # not _last_saved_step
        self._last_global_step_saved, self._last_checkpoint_saved = marks

    def _save_last_checkpoint(self, trainer, monitor_candidates) -> None:
        super()._save_last_checkpoint(trainer, monitor_candidates)
        if self.save_last:
            self._last_saved_step = trainer.global_step

    def _validate_final_weights(self, trainer, reason: str) -> None:
        """Run the fit's validation loop once more on the current weights (as the epoch loop does)."""
        if not self.final_validation or trainer.global_step == self._validated_step or trainer.global_step == 0:
            return
        if not trainer.enable_validation:  # no val data, no validation_step, or limit_val_batches=0
            return
        val_loop = trainer.fit_loop.epoch_loop.val_loop
        rank_zero_info(
            f"{reason}: validating the final weights (epoch {trainer.current_epoch}, step {trainer.global_step})"
        )
        stage = trainer.state.stage
        trainer.validating = True
        try:
            val_loop.run()
        finally:
            trainer.state.stage = stage

    def _finish(self, trainer, pl_module, reason: str) -> None:
        if trainer.fast_dev_run or trainer.sanity_checking:
            return
        self._validate_final_weights(trainer, reason)  # -> on_validation_end: top-k and last
        if self.save_last and self._last_saved_step != trainer.global_step:
            self._save_last_checkpoint(trainer, self._monitor_candidates(trainer))

    def on_train_end(self, trainer, pl_module) -> None:
        self._finish(trainer, pl_module, "fit ended")
        super().on_train_end(trainer, pl_module)

    def on_exception(self, trainer, pl_module, exception: BaseException) -> None:
        if isinstance(exception, KeyboardInterrupt) and trainer.state.fn == TrainerFn.FITTING:
            self._finish(trainer, pl_module, "KeyboardInterrupt")
        super().on_exception(trainer, pl_module, exception)


def plot_metrics_csv(
    csv_path: Path, png_path: Path, monitor: str | None = None, time_key: str = "time/wall_min"
) -> Path | None:
    """Plot every numeric column of a Lightning ``metrics.csv`` against step (ultralytics' results.png).

    When the CSV has the wall-clock column ``time_key`` (``RunSummary`` logs it at each validation), the first
    panel is ``monitor`` against wall minutes: the budget/accuracy trade-off of the run."""
    if not csv_path.exists():
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(csv_path) as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return None
    keys = [k for k in rows[0] if k not in ("step", "epoch", time_key) and not k.startswith("lr-")]
    series = {}
    for k in keys:
        pts = [(float(r["step"] or 0), float(r[k])) for r in rows if r.get(k) not in (None, "")]
        if pts:
            series[k] = pts
    timed = []
    if monitor:
        timed = [(float(r[time_key]), float(r[monitor])) for r in rows if r.get(time_key) and r.get(monitor)]
    if not series:
        return None
    panels = ([("time", monitor, timed)] if timed else []) + [("step", k, pts) for k, pts in series.items()]
    n = len(panels)
    cols = min(4, n)
    nrows = math.ceil(n / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(4 * cols, 3 * nrows), squeeze=False)
    for ax, (x_kind, k, pts) in zip(axes.flat, panels):
        xs, ys = zip(*pts)
        ax.plot(xs, ys, marker="." if len(xs) < 50 else None)
        if x_kind == "time":
            ax.set_title(f"{k} vs wall time", fontsize=9, fontweight="bold")
            ax.set_xlabel("wall minutes since fit start", fontsize=8)
            ax.annotate(f"{ys[-1]:.3f}", (xs[-1], ys[-1]), fontsize=8, ha="right", va="bottom")
        else:
            ax.set_title(k, fontsize=9)
            ax.set_xlabel("step", fontsize=8)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.tight_layout()
    tmp = png_path.with_name(f".{png_path.stem}.tmp{png_path.suffix}")
    fig.savefig(tmp, dpi=100)
    plt.close(fig)
    tmp.replace(png_path)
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
    validation excluded, logged per epoch as ``train/img_per_s`` and printed for the whole run, with the share
    of that time the loop waited for the next batch (``train/data_wait_frac``: the loader is the bottleneck
    when it is large); and logs
    ``time/wall_min`` (wall minutes since the fit started, validation included, continued across a resume)
    with every validation, so ``results.png`` draws the monitored metric against wall time.
    """

    def __init__(self, output_dir: str, monitor: str | None = None, mode: str = "max"):
        self.output_dir = Path(output_dir)
        self.monitor = monitor
        self.mode = mode
        self.images = self.seconds = self.wait_seconds = 0.0
        self._epoch_images = self._epoch_seconds = self._epoch_wait = 0.0
        self._t = None
        self._wait = 0.0
        self._wall_offset_s = 0.0  # wall seconds of the run before a resume
        self._fit_t0: float | None = None

    def wall_seconds(self) -> float:
        """Wall seconds of training so far (this process plus the runs it resumed from)."""
        return self._wall_offset_s + (time.perf_counter() - self._fit_t0 if self._fit_t0 is not None else 0.0)

    def state_dict(self) -> dict:
        return {"wall_seconds": self.wall_seconds(), "images": self.images, "seconds": self.seconds}

    def load_state_dict(self, state_dict: dict) -> None:
        self._wall_offset_s = float(state_dict.get("wall_seconds", 0.0))
        self.images = float(state_dict.get("images", 0.0))
        self.seconds = float(state_dict.get("seconds", 0.0))

    def on_train_start(self, trainer, pl_module) -> None:
        self._fit_t0 = time.perf_counter()

    def on_validation_epoch_end(self, trainer, pl_module) -> None:
        if trainer.sanity_checking or trainer.state.fn != TrainerFn.FITTING:
            return
        pl_module.log("time/wall_min", self.wall_seconds() / 60.0, sync_dist=True)

    def on_train_epoch_start(self, trainer, pl_module) -> None:
        self._t = time.perf_counter()
        self._epoch_images = self._epoch_seconds = self._epoch_wait = 0.0

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx) -> None:
        # from the end of the previous batch to here: fetching this batch (+ the loop's own bookkeeping)
        self._wait = time.perf_counter() - self._t if self._t is not None else 0.0

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx) -> None:
        now = time.perf_counter()
        if self._t is not None and trainer.current_epoch + batch_idx > 0:  # the first batch carries warm-up
            self._epoch_images += _batch_len(batch)
            self._epoch_seconds += now - self._t
            self._epoch_wait += self._wait
        self._t = now

    def on_train_epoch_end(self, trainer, pl_module) -> None:
        self.images += self._epoch_images
        self.seconds += self._epoch_seconds
        self.wait_seconds += self._epoch_wait
        if self._epoch_seconds > 0:
            pl_module.log("train/img_per_s", self._epoch_images / self._epoch_seconds, on_epoch=True, sync_dist=True)
            pl_module.log("train/data_wait_frac", self._epoch_wait / self._epoch_seconds, on_epoch=True, sync_dist=True)

    def on_exception(self, trainer, pl_module, exception: BaseException) -> None:
        if isinstance(exception, KeyboardInterrupt) and trainer.state.fn == TrainerFn.FITTING:
            ckpt = trainer.checkpoint_callback  # its on_exception runs after this one (checkpoints go last)
            if isinstance(ckpt, FinalStateCheckpoint):
                ckpt._finish(trainer, pl_module, "KeyboardInterrupt")
            self.on_fit_end(trainer, pl_module)

    def on_fit_end(self, trainer, pl_module) -> None:
        if trainer.global_rank != 0 or trainer.sanity_checking:
            return
        for logger in trainer.loggers:  # flush the final validation row before drawing
            logger.save()
        png = plot_metrics_csv(self.output_dir / "metrics.csv", self.output_dir / "results.png", self.monitor)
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
                f"data loading included, validation excluded; waiting for data "
                f"{100 * self.wait_seconds / self.seconds:.1f}% of it)"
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
