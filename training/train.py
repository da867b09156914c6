"""``train(cfg)``: instantiate data, model, callbacks, loggers and trainer from the Hydra config; fit; test."""

from __future__ import annotations

import os

import hydra
import lightning as L
import torch
from omegaconf import DictConfig


def _instantiate_all(group: DictConfig | None) -> list:
    return [hydra.utils.instantiate(c) for c in (group or {}).values() if c is not None and "_target_" in c]


def train(cfg: DictConfig) -> dict:
    """Fit ``cfg.model`` on ``cfg.data``; return the final metrics (callback_metrics as floats)."""
    if cfg.get("torch_threads"):
        torch.set_num_threads(int(cfg.torch_threads))
    L.seed_everything(cfg.seed, workers=True)
    from sim_datagen.default_set import prepare_data_config

    prepare_data_config(cfg.data)  # the default synthetic set is generated when missing; drops data.auto_generate
    datamodule = hydra.utils.instantiate(cfg.data)
    model = hydra.utils.instantiate(cfg.model, _recursive_=False)
    callbacks = _instantiate_all(cfg.get("callbacks"))
    loggers = _instantiate_all(cfg.get("logger"))
    trainer: L.Trainer = hydra.utils.instantiate(cfg.trainer, callbacks=callbacks, logger=loggers or False)
    ckpt_path = cfg.get("ckpt_path")
    if ckpt_path and not os.path.exists(ckpt_path):
        from datasets.errors import ConfigError

        raise ConfigError(f"ckpt_path={ckpt_path} does not exist; pass the path of a last.ckpt to resume")
    trainer.fit(model, datamodule=datamodule, ckpt_path=ckpt_path)
    metrics = {k: float(v) for k, v in trainer.callback_metrics.items()}
    if cfg.get("test") and not trainer.fast_dev_run:
        best = trainer.checkpoint_callback.best_model_path if trainer.checkpoint_callback else ""
        if getattr(datamodule, "val_subset", None):  # fit validated a subset: score the whole val split once
            for r in trainer.validate(model, datamodule=datamodule, ckpt_path=best or None, weights_only=False):
                metrics.update({k: float(v) for k, v in r.items()})
        results = trainer.test(model, datamodule=datamodule, ckpt_path=best or None, weights_only=False)
        for r in results:
            metrics.update({k: float(v) for k, v in r.items()})
    return metrics
