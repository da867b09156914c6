"""Whatever ends a fit (timer, max_epochs, max_steps, Ctrl-C), last.ckpt is the final state and it was validated.

``training.callbacks.FinalStateCheckpoint`` is the checkpoint callback of ``conf/callbacks/default.yaml`` (every
model: segmentation, grasp, super-resolution). Most tests use a tiny regression module (fast); the last one runs
the segmentation trainer through ``training.train.train`` with a ``max_time`` stop between validation epochs.
"""

from __future__ import annotations

import csv
import warnings
from pathlib import Path

import lightning as L
import pytest
import torch
from lightning.pytorch.callbacks import Callback, Timer
from torch.utils.data import DataLoader, TensorDataset

from tests.test_seg_training import make_tiny_scenes
from training.callbacks import FinalStateCheckpoint


class TinyRegressor(L.LightningModule):
    """y = 2x; val/score = -MSE, logged once per validation epoch; counts its validations."""

    def __init__(self):
        super().__init__()
        self.lin = torch.nn.Linear(1, 1)
        self.validated_at: list[int] = []

    def training_step(self, batch, batch_idx):
        x, y = batch
        return torch.nn.functional.mse_loss(self.lin(x), y)

    def validation_step(self, batch, batch_idx):
        x, y = batch
        self.log("val/score", -torch.nn.functional.mse_loss(self.lin(x), y))

    def on_validation_epoch_end(self):
        if not self.trainer.sanity_checking:
            self.validated_at.append(int(self.global_step))

    def configure_optimizers(self):
        return torch.optim.SGD(self.parameters(), lr=0.05)


def _loader(n=16):
    x = torch.linspace(-1, 1, n)[:, None]
    return DataLoader(TensorDataset(x, 2 * x), batch_size=4)  # 4 batches per epoch


class StopAtBatch(Callback):
    """Ends the fit after ``n`` training batches, as the Timer or early stopping do (``trainer.should_stop``),
    or by raising KeyboardInterrupt (Ctrl-C)."""

    def __init__(self, n: int, ctrl_c: bool = False):
        self.n, self.ctrl_c, self.seen = n, ctrl_c, 0

    def on_train_batch_end(self, trainer, *args):
        self.seen += 1
        if self.seen == self.n:
            if self.ctrl_c:
                raise KeyboardInterrupt
            trainer.should_stop = True


def _fit(tmp_path: Path, extra_callbacks=(), **trainer_kw):
    model = TinyRegressor()
    ckpt = FinalStateCheckpoint(
        dirpath=tmp_path / "ckpt",
        filename="best-{epoch:03d}",
        monitor="val/score",
        mode="max",
        save_last=True,
    )
    trainer = L.Trainer(
        accelerator="cpu", logger=L.pytorch.loggers.CSVLogger(tmp_path, name="", version=""),
        callbacks=[ckpt, *extra_callbacks], enable_progress_bar=False, enable_model_summary=False,
        num_sanity_val_steps=0, log_every_n_steps=1, **trainer_kw,
    )  # fmt: skip
    return model, trainer, ckpt


def _last(tmp_path: Path) -> dict:
    return torch.load(tmp_path / "ckpt" / "last.ckpt", map_location="cpu", weights_only=False)


def _assert_final_state(model, trainer, tmp_path):
    last = _last(tmp_path)
    assert last["global_step"] == trainer.global_step and last["epoch"] == trainer.current_epoch
    assert torch.equal(last["state_dict"]["lin.weight"], model.lin.weight.detach())
    assert model.validated_at[-1] == trainer.global_step  # the final weights were validated
    rows = list(csv.DictReader(open(tmp_path / "metrics.csv")))
    val_steps = [int(r["step"]) for r in rows if r.get("val/score")]
    assert len(val_steps) == len(model.validated_at)  # metrics.csv has the final validation row
    assert val_steps[-1] >= trainer.global_step - 1  # (in-epoch validations log at the 0-based batch index)


def test_timer_stop_between_validation_epochs_keeps_the_final_weights(tmp_path):
    """The real Timer, on a fake clock of 1 s per training batch: 15 s = 3.75 epochs, validation every 3."""
    timer = Timer(duration={"seconds": 15}, interval="step")
    timer.time_elapsed = lambda stage="train": float(trainer.fit_loop.total_batch_idx + 1)
    model, trainer, ckpt = _fit(tmp_path, [timer], max_epochs=30, check_val_every_n_epoch=3)
    trainer.fit(model, _loader(), _loader())
    assert trainer.global_step == 15  # stopped in the 4th epoch, which is not a validation epoch
    assert model.validated_at == [12, 15]
    _assert_final_state(model, trainer, tmp_path)
    # the best checkpoint saw the final validation: its score is the best of both
    assert float(ckpt.best_model_score) == pytest.approx(float(trainer.callback_metrics["val/score"]))


def test_max_epochs_not_a_multiple_of_the_validation_interval(tmp_path):
    model, trainer, _ = _fit(tmp_path, max_epochs=4, check_val_every_n_epoch=3)
    trainer.fit(model, _loader(), _loader())
    assert model.validated_at == [12, 16]
    _assert_final_state(model, trainer, tmp_path)


def test_max_steps_mid_epoch_and_no_duplicate_validation(tmp_path):
    model, trainer, _ = _fit(tmp_path, max_steps=6, check_val_every_n_epoch=1)
    trainer.fit(model, _loader(), _loader())
    assert model.validated_at == [4, 6]
    _assert_final_state(model, trainer, tmp_path)
    # a fit whose last step was validated is not validated twice
    model2, trainer2, _ = _fit(tmp_path / "b", max_epochs=2, check_val_every_n_epoch=1)
    trainer2.fit(model2, _loader(), _loader())
    assert model2.validated_at == [4, 8]


def test_early_stop_request_mid_epoch(tmp_path):
    model, trainer, _ = _fit(tmp_path, [StopAtBatch(6)], max_epochs=10, check_val_every_n_epoch=5)
    trainer.fit(model, _loader(), _loader())
    assert trainer.global_step == 6 and model.validated_at == [6]
    _assert_final_state(model, trainer, tmp_path)


def test_keyboard_interrupt_validates_and_saves_the_final_state(tmp_path):
    model, trainer, _ = _fit(
        tmp_path, [StopAtBatch(7, ctrl_c=True)], max_epochs=10, check_val_every_n_epoch=5
    )
    with pytest.raises(SystemExit):  # Lightning's graceful Ctrl-C shutdown exits with status 1
        trainer.fit(model, _loader(), _loader())
    last = _last(tmp_path)
    assert last["global_step"] == trainer.global_step == 7
    assert torch.equal(last["state_dict"]["lin.weight"], model.lin.weight.detach())
    assert model.validated_at == [7]


class KillAtBatch(Callback):
    """Stands for a SIGKILL or a lost machine: an exception out of the fit after ``n`` training batches."""

    def __init__(self, n: int):
        self.n, self.seen = n, 0

    def on_train_batch_end(self, trainer, *args):
        self.seen += 1
        if self.seen == self.n:
            raise RuntimeError("killed")


def test_a_killed_run_resumes_from_its_last_epoch_end(tmp_path):
    """Validation every 3 epochs, killed in the 3rd before its validation: last.ckpt is the end of epoch 2
    (step 8; before, no last.ckpt existed until step 12), and the run resumes there at an epoch boundary."""
    model, trainer, _ = _fit(tmp_path, [KillAtBatch(10)], max_epochs=4, check_val_every_n_epoch=3)
    with pytest.raises(RuntimeError, match="killed"):
        trainer.fit(model, _loader(), _loader())
    assert model.validated_at == [] and _last(tmp_path)["global_step"] == 8
    resumed = tmp_path / "resumed"
    model2, trainer2, _ = _fit(resumed, max_epochs=4, check_val_every_n_epoch=3)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        trainer2.fit(model2, _loader(), _loader(), ckpt_path=tmp_path / "ckpt" / "last.ckpt")
    assert not [w for w in caught if "before the epoch ended" in str(w.message)]
    assert model2.validated_at == [12, 16]
    _assert_final_state(model2, trainer2, resumed)


def test_last_every_epoch_off_keeps_only_validated_checkpoints(tmp_path):
    model, trainer, ckpt = _fit(tmp_path, [KillAtBatch(10)], max_epochs=4, check_val_every_n_epoch=3)
    ckpt.last_every_epoch = False
    with pytest.raises(RuntimeError, match="killed"):
        trainer.fit(model, _loader(), _loader())
    assert not (tmp_path / "ckpt" / "last.ckpt").exists()


def test_seg_trainer_max_time_stop_between_validations(tmp_path, monkeypatch):
    """``python -m training model=yolov5_seg trainer.max_time=... check_val_every_n_epoch=3`` on tiny scenes,
    the Timer on a fake clock of 1 s per batch: 9 s = 4.5 epochs of 2 batches, validated at epoch 3 and at
    the stop; last.ckpt is the final step; metrics.csv has the final row with its wall time; results.png."""
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import open_dict

    from tests.test_seg_training import compose_cfg
    from training.train import train

    tiny_root = make_tiny_scenes(tmp_path / "tiny")

    def tick(self, trainer, *args, **kwargs):
        self._fake_s = getattr(self, "_fake_s", 0.0) + 1.0
        return real_batch_end(self, trainer, *args, **kwargs)

    real_batch_end = Timer.on_train_batch_end
    monkeypatch.setattr(Timer, "on_train_batch_end", tick)
    monkeypatch.setattr(Timer, "time_elapsed", lambda self, stage="train": getattr(self, "_fake_s", 0.0))
    cfg = compose_cfg(
        ["model=yolov5_seg", "experiment=seg_smoke", f"data.root={tiny_root}", "data.imgsz=64",
         f"hydra.run.dir={tmp_path / 'run'}", "trainer.max_epochs=50", "+trainer.max_time=00:00:00:09",
         "trainer.check_val_every_n_epoch=3", "model.optim.nbs=2", "logger=csv"]
    )  # fmt: skip
    HydraConfig.instance().set_config(cfg)
    with open_dict(cfg):
        cfg.paths.output_dir = str(tmp_path / "run")
    metrics = train(cfg)
    tmp_path = tmp_path / "run"
    last = torch.load(tmp_path / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=False)
    assert last["global_step"] == 9 and last["epoch"] == 5  # the stopped epoch counts as completed
    rows = list(csv.DictReader(open(tmp_path / "metrics.csv")))
    val = [r for r in rows if r.get("val/mask_map50")]
    assert len(val) == 2 and int(val[-1]["step"]) >= 8
    assert float(val[-1]["time/wall_min"]) > float(val[0]["time/wall_min"]) > 0
    assert float(val[-1]["val/mask_map50"]) == pytest.approx(metrics["val/mask_map50"])
    assert last["seg_best_metrics"]  # the module's own best-by-validation metrics travel in the checkpoint
    assert (tmp_path / "results.png").stat().st_size > 10_000


def test_fit_without_validation_still_leaves_the_final_state(tmp_path):
    model, trainer, _ = _fit(tmp_path, max_steps=6)
    trainer.fit(model, _loader())  # no val loader: nothing to validate, last.ckpt is still the final step
    assert model.validated_at == [] and _last(tmp_path)["global_step"] == 6


def test_resume_from_the_final_state_continues_where_the_timer_stopped(tmp_path):
    model, trainer, _ = _fit(tmp_path, [StopAtBatch(6)], max_epochs=4, check_val_every_n_epoch=3)
    trainer.fit(model, _loader(), _loader())  # stopped in epoch 2 after 6 steps, validated there
    model2, trainer2, _ = _fit(tmp_path, max_epochs=4, check_val_every_n_epoch=3)
    trainer2.fit(model2, _loader(), _loader(), ckpt_path=str(tmp_path / "ckpt" / "last.ckpt"))
    assert trainer2.global_step == 6 + 4 * (4 - 2)  # epochs 2 and 3 (the stopped epoch counts as done)
    assert model2.validated_at == [10, 14] and _last(tmp_path)["global_step"] == 14
