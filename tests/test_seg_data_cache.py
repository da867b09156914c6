"""Segmentation input pipeline: ``data.cache`` (ram | none, memory check) and ``data.val_subset``."""

from __future__ import annotations

from types import SimpleNamespace

import pytest
import torch
from lightning.pytorch.trainer.states import TrainerFn

from datasets.errors import ConfigError
from datasets.seg_data import SegDataModule
from tests.test_seg_training import make_tiny_scenes


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    root = make_tiny_scenes(tmp_path_factory.mktemp("cache") / "s", n=6)
    (root / "splits" / "val.txt").write_text("\n".join(f"scene_{i:06d}" for i in range(6)))
    return root


def _first_batch(dm: SegDataModule) -> dict:
    dm.aug = {"mosaic": 0.0}
    loader = dm._loader("train", train=False)  # no augmentation: deterministic
    return next(iter(loader))


def test_cache_none_decodes_in_the_loader_and_gives_the_same_batches(scenes):
    ram = SegDataModule(root=str(scenes), imgsz=128, batch_size=3, num_workers=0, cache="ram")
    ram.setup("fit")
    lazy = SegDataModule(root=str(scenes), imgsz=128, batch_size=3, num_workers=0, cache="none")
    lazy.setup("fit")
    assert ram.cache_mb == pytest.approx(6 * (96 * 128 * 3 + 96 * 128 * 2) / 1e6)
    assert all(r.sample is not None for r in ram.records["train"])
    assert all(r.sample is None for r in lazy.records["train"]) and lazy.cache_mb == 0
    a, b = _first_batch(ram), _first_batch(lazy)
    assert torch.equal(a["images"], b["images"]) and torch.equal(a["masks"], b["masks"])
    assert torch.equal(a["targets"], b["targets"]) and a["meta"] == b["meta"]


def test_ram_cache_that_does_not_fit_falls_back_with_a_warning(scenes, monkeypatch):
    import datasets.seg_data as seg_data

    monkeypatch.setattr(seg_data.psutil, "virtual_memory", lambda: SimpleNamespace(available=100_000))
    dm = SegDataModule(root=str(scenes), imgsz=128, num_workers=0, cache="ram")
    with pytest.warns(
        UserWarning, match=r"data.cache=ram needs ~0 MB for 6 training scenes.*data.cache=none"
    ):
        dm.setup("fit")
    assert dm.cache == "none" and all(r.sample is None for r in dm.records["train"])


def test_bad_cache_and_val_subset_values_name_the_key():
    with pytest.raises(ConfigError, match="data.cache='disk': choose one of ram, none"):
        SegDataModule(root="x", imgsz=128, cache="disk")
    with pytest.raises(ConfigError, match="data.val_subset=0"):
        SegDataModule(root="x", imgsz=128, val_subset=0)


def test_val_subset_is_fixed_during_fit_and_full_otherwise(scenes):
    dm = SegDataModule(root=str(scenes), imgsz=128, batch_size=2, num_workers=0, val_subset=4)
    dm.setup("fit")
    dm.trainer = SimpleNamespace(state=SimpleNamespace(fn=TrainerFn.FITTING))
    seen = [[m["index"] for b in dm.val_dataloader() for m in b["meta"]] for _ in range(2)]
    assert seen[0] == seen[1] and len(seen[0]) == 4 and len(set(seen[0])) == 4  # same 4 scenes every epoch
    dm.trainer = SimpleNamespace(state=SimpleNamespace(fn=TrainerFn.VALIDATING))
    assert sorted(m["index"] for b in dm.val_dataloader() for m in b["meta"]) == list(range(6))
    assert len(dm.test_dataloader().dataset) == 2
