"""Instance-segmentation data: synthetic scene folders or a user's LabelMe folder -> YOLO batches.

Layouts read (DESIGN.md data contract):
- synthetic: ``root/splits/{train,val,test}.txt`` (scene ids) and ``root/<id>/<id>.json`` (LabelMe) + ``rgb.png``;
- a user's LabelMe folder (``data=labelme data.root=...``): ``root/*.json`` next to their images; with no
  ``splits/`` folder the files are split by a seeded shuffle (val/test fractions from the config).

``data.cache=ram`` (default, ultralytics' ``cache=ram``): every training scene is decoded once
(``datasets.labelme.load_labelme``) and kept at training resolution (longest side = imgsz) as an RGB image + a
uint16 instance-id map, so the loader worker only augments (v2 at imgsz 320: 384 kB a scene, 806 MB for its
2100 training scenes). The estimate is checked against the free RAM before decoding; a set that would not fit
falls back to ``cache=none`` (decode in the loader worker at every use: ~12 ms a scene, x4 with mosaic) with a
warning. Evaluation splits are always decoded once, and keep the ground truth at the original resolution as
COCO RLEs for pycocotools.

``data.val_subset=N``: validation during fit uses a fixed subset of N val scenes (a seeded choice, the same
every epoch), so it is cheap enough to run every epoch; ``trainer.validate`` after fit (``training.train``
does it when a subset is set) and ``trainer.test`` use the full splits.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import random
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import lightning as L
import numpy as np
import psutil
import torch
from lightning.pytorch.trainer.states import TrainerFn
from pycocotools import mask as mask_utils
from torch.utils.data import DataLoader, Dataset, Subset
from tqdm import tqdm

from datasets.errors import DataError
from datasets.labelme import DEFAULT_CLASS_NAMES, LabelmeWarning, find_labelme_files, load_labelme
from datasets.seg_transforms import Sample, apply_transform, build_transform, resize_longest
from datasets.splits import split_files_digest

SPLITS = ("train", "val", "test")
CACHE_CHOICES = ("ram", "none")
RAM_FRACTION = 0.7  # cache=ram only if the estimate fits in this fraction of the available memory


@dataclass
class SceneRecord:
    scene_id: str
    sample: Sample | None  # cache resolution; None with cache=none (decoded from ``path`` at every use)
    orig_hw: tuple[int, int]
    gt_rles: list = field(default_factory=list)  # original-resolution COCO RLEs (evaluation splits)
    path: Path | None = None


def resolve_classes(classes) -> list[str]:
    return list(DEFAULT_CLASS_NAMES) if classes is None else [str(c) for c in classes]


def split_files(root: Path, val_fraction: float, test_fraction: float, seed: int) -> dict[str, list[Path]]:
    """JSON files per split: from ``root/splits/*.txt`` when present, else a seeded shuffle of the folder."""
    if not root.is_dir():
        raise DataError(
            f"data.root={root} does not exist; generate scenes (python -m sim_datagen) or point it at a LabelMe folder"
        )
    split_dir = root / "splits"
    if split_dir.is_dir():
        out = {}
        for split in SPLITS:
            f = split_dir / f"{split}.txt"
            if not f.is_file():
                raise DataError(
                    f"{f} is missing; the scene folder needs splits/train.txt, val.txt and test.txt"
                )
            ids = [line.strip() for line in f.read_text().splitlines() if line.strip()]
            paths = [root / i / f"{i}.json" for i in ids]
            missing = [p for p in paths if not p.is_file()]
            if missing:
                raise DataError(f"{f}: {len(missing)} listed scenes have no LabelMe JSON, e.g. {missing[0]}")
            out[split] = paths
        if not out["train"]:
            raise DataError(f"{split_dir / 'train.txt'} lists no scenes")
        return out
    files = find_labelme_files(root)
    if not files:
        raise DataError(
            f"data.root={root} has no LabelMe .json files (and no splits/ folder); label images with labelme first"
        )
    files = sorted(files)
    random.Random(seed).shuffle(files)
    n_val = max(1, round(len(files) * val_fraction)) if len(files) > 2 else 0
    n_test = round(len(files) * test_fraction) if len(files) > 3 else 0
    return {
        "val": files[:n_val],
        "test": files[n_val : n_val + n_test],
        "train": files[n_val + n_test :] or files,
    }


def load_scene(json_path: Path, classes: list[str], imgsz: int, keep_rles: bool) -> SceneRecord:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LabelmeWarning)
        s = load_labelme(json_path, classes, strict=False, load_image=True)
    ins = np.zeros((s.height, s.width), np.uint16)
    for k, m in enumerate(s.masks):  # load_labelme's masks are disjoint (later shapes own the pixel)
        ins[m] = k + 1
    sample, _ = resize_longest(Sample(s.image, ins, s.class_ids.astype(np.int64)), imgsz)
    rles = []
    if keep_rles:
        for m in s.masks:
            rle = mask_utils.encode(np.asfortranarray(m.astype(np.uint8)))
            rle["counts"] = rle["counts"].decode("ascii")
            rles.append(rle)
    return SceneRecord(json_path.stem, sample, (s.height, s.width), rles, Path(json_path))


def sample_nbytes(sample: Sample) -> int:
    return int(sample.image.nbytes + sample.instances.nbytes)


class SegDataset(Dataset):
    """Items: image (3, S, S) uint8 tensor, masks (N, S, S) bool, class_ids (N,), boxes (N, 4) xyxy, meta."""

    def __init__(
        self,
        records: list[SceneRecord],
        imgsz: int,
        augment: bool,
        aug: dict | None = None,
        mosaic_open=None,
        classes: list[str] | None = None,
    ):
        self.records, self.imgsz, self.augment = records, imgsz, augment
        self.classes = resolve_classes(classes)
        self.aug = dict(aug or {})
        self.transform = build_transform(imgsz, augment, **self.aug)
        self.transform_single = build_transform(imgsz, augment, **{**self.aug, "mosaic": 0.0})
        self.use_mosaic = augment and self.aug.get("mosaic", 1.0) > 0
        # A shared flag (multiprocessing.Value) that the main process clears to close mosaic for the last
        # epochs; forked (persistent) loader workers see the change without being restarted.
        self.mosaic_open = mosaic_open

    @property
    def mosaic(self) -> bool:
        return self.use_mosaic and (self.mosaic_open is None or bool(self.mosaic_open.value))

    def __len__(self) -> int:
        return len(self.records)

    def sample(self, i: int) -> Sample:
        """Scene i at cache resolution: from the RAM cache, or decoded now (``cache=none``)."""
        rec = self.records[i]
        if rec.sample is not None:
            return rec.sample
        return load_scene(rec.path, self.classes, self.imgsz, keep_rles=False).sample

    def __getitem__(self, i: int) -> dict:
        rec = self.records[i]
        others = [self.sample(j) for j in random.choices(range(len(self)), k=3)] if self.mosaic else None
        out = apply_transform(self.transform if others else self.transform_single, self.sample(i), others)
        h0, w0 = rec.orig_hw
        r = self.imgsz / max(h0, w0)
        pad = ((self.imgsz - round(w0 * r)) / 2, (self.imgsz - round(h0 * r)) / 2)
        meta = {"index": i, "scene_id": rec.scene_id, "orig_hw": rec.orig_hw, "ratio": (r, r), "pad": pad}
        return {
            "image": torch.from_numpy(np.ascontiguousarray(out["image"].transpose(2, 0, 1))),
            "masks": torch.from_numpy(out["masks"]),
            "class_ids": torch.from_numpy(out["class_ids"]),
            "boxes": torch.from_numpy(out["boxes"]),
            "meta": meta,
        }


def collate_seg(items: list[dict]) -> dict:
    """Batch: images (B, 3, S, S) float [0, 1]; targets (nt, 6) [image, class, x, y, w, h] normalised;
    masks (nt, S, S) uint8 aligned with targets; meta list."""
    images = torch.stack([it["image"] for it in items]).float() / 255.0
    s_h, s_w = images.shape[2:]
    rows, masks = [], []
    for b, it in enumerate(items):
        bx = it["boxes"]
        if len(bx):
            xywh = torch.stack(
                (
                    (bx[:, 0] + bx[:, 2]) / 2 / s_w,
                    (bx[:, 1] + bx[:, 3]) / 2 / s_h,
                    (bx[:, 2] - bx[:, 0]) / s_w,
                    (bx[:, 3] - bx[:, 1]) / s_h,
                ),
                1,
            )
            rows.append(
                torch.cat((torch.full((len(bx), 1), float(b)), it["class_ids"][:, None].float(), xywh), 1)
            )
            masks.append(it["masks"].to(torch.uint8))
    targets = torch.cat(rows) if rows else torch.zeros((0, 6))
    masks = torch.cat(masks) if masks else torch.zeros((0, s_h, s_w), dtype=torch.uint8)
    return {"images": images, "targets": targets, "masks": masks, "meta": [it["meta"] for it in items]}


class SegDataModule(L.LightningDataModule):
    """Synthetic scenes or a LabelMe folder; decoded once, augmented per epoch (``aug`` = YOLOv5 hyp keys)."""

    def __init__(
        self,
        root: str,
        classes: list[str] | None = None,
        imgsz: int = 640,
        batch_size: int = 16,
        num_workers: int = 2,
        val_fraction: float = 0.2,
        test_fraction: float = 0.1,
        seed: int = 0,
        limit_scenes: int | None = None,
        aug: dict | None = None,
        cache: str = "ram",
        val_subset: int | None = None,
    ):
        super().__init__()
        self.root = Path(root) if root else None
        self.classes = resolve_classes(classes)
        self.imgsz, self.batch_size, self.num_workers = int(imgsz), int(batch_size), int(num_workers)
        self.val_fraction, self.test_fraction, self.seed = val_fraction, test_fraction, seed
        self.limit_scenes = limit_scenes
        self.aug = dict(aug or {})
        self.records: dict[str, list[SceneRecord]] = {}
        self.mosaic_open = mp.Value("b", 1, lock=False)
        from datasets.errors import ConfigError

        if self.imgsz % 32:
            raise ConfigError(f"data.imgsz={imgsz} must be a multiple of 32")
        self.cache = "none" if cache in (None, False) else str(cache)
        if self.cache not in CACHE_CHOICES:
            raise ConfigError(f"data.cache={cache!r}: choose one of {', '.join(CACHE_CHOICES)}")
        if val_subset is not None and int(val_subset) < 1:
            raise ConfigError(f"data.val_subset={val_subset}: a number of val scenes >= 1, or null for all")
        self.val_subset = None if val_subset is None else int(val_subset)
        self.cache_mb = 0.0  # RAM held by the training-scene cache, measured after decoding

    @property
    def data_version(self) -> str:
        """Dataset root + a hash of its catalog (or of the split lists) + scene counts."""
        if self.root is None:
            return ""
        counts = ",".join(f"{k}={len(v)}" for k, v in self.records.items())
        return f"{self.root.parent.name}/{self.root.name}@{split_files_digest(self.root)} ({counts})"

    def setup(self, stage: str | None = None) -> None:
        if self.records:
            return
        if self.root is None:
            raise DataError("data.root is not set; pass data.root=/path/to/scenes (or to a LabelMe folder)")
        files = split_files(self.root, self.val_fraction, self.test_fraction, self.seed)
        for split, paths in files.items():
            if self.limit_scenes:
                paths = paths[: int(self.limit_scenes)]
            if split == "train" and (self.cache == "none" or not self._ram_cache_fits(paths)):
                self.records[split] = [self._lazy_record(p) for p in paths]
                continue
            self.records[split] = [
                self._decode(p, keep_rles=split != "train")
                for p in tqdm(paths, desc=f"decode {split}", unit="scene", disable=None, leave=False)
            ]
            if split == "train":
                self.cache_mb = sum(sample_nbytes(r.sample) for r in self.records[split]) / 1e6
                print(f"data.cache=ram: {len(paths)} training scenes decoded once, {self.cache_mb:.0f} MB in RAM")
        if not self.records["val"]:
            self.records["val"] = self.records["train"][: max(1, len(self.records["train"]) // 5)]

    # Decoded scenes shared by the data modules of one process, when a caller that trains many runs on the same
    # data (the ablation report) turns it on; keyed by file, its mtime, classes, imgsz and whether RLEs are kept.
    keep_decoded: bool = False
    _decoded: dict = {}

    def _decode(self, path: Path, keep_rles: bool) -> SceneRecord:
        if not SegDataModule.keep_decoded:
            return load_scene(path, self.classes, self.imgsz, keep_rles=keep_rles)
        key = (str(Path(path).resolve()), Path(path).stat().st_mtime_ns, tuple(self.classes), self.imgsz, keep_rles)
        if key not in SegDataModule._decoded:
            SegDataModule._decoded[key] = load_scene(path, self.classes, self.imgsz, keep_rles=keep_rles)
        return SegDataModule._decoded[key]

    def _ram_cache_fits(self, paths: list[Path]) -> bool:
        """Estimate the RAM cache from the first scene; False (with a warning) if it would not fit."""
        if not paths:
            return True
        one = sample_nbytes(load_scene(paths[0], self.classes, self.imgsz, keep_rles=False).sample)
        need, free = one * len(paths), psutil.virtual_memory().available
        if need <= RAM_FRACTION * free:
            return True
        warnings.warn(
            f"data.cache=ram needs ~{need / 1e6:.0f} MB for {len(paths)} training scenes at imgsz {self.imgsz} "
            f"but {free / 1e6:.0f} MB are available; decoding in the loader instead (data.cache=none). "
            f"Lower data.imgsz, data.limit_scenes, or free memory to cache.",
            stacklevel=2,
        )
        self.cache = "none"
        return False

    def _lazy_record(self, path: Path) -> SceneRecord:
        """A training scene decoded at every use (cache=none): only its id and original size are read now."""
        try:
            raw = json.loads(Path(path).read_text())
            hw = (int(raw["imageHeight"]), int(raw["imageWidth"]))
        except (OSError, ValueError, KeyError, TypeError) as err:
            raise DataError(f"{path}: cannot read imageHeight/imageWidth ({err}); is it a LabelMe JSON?") from err
        return SceneRecord(path.stem, None, hw, [], path)

    def val_indices(self) -> list[int]:
        """The fixed validation subset used during fit (seeded, sorted), or every val scene."""
        n = len(self.records["val"])
        if not self.val_subset or self.val_subset >= n:
            return list(range(n))
        return sorted(random.Random(self.seed).sample(range(n), self.val_subset))

    def close_mosaic(self) -> bool:
        """Turn mosaic off for the rest of training (ultralytics' ``close_mosaic``); False if it was not on."""
        was_open = bool(self.mosaic_open.value) and self.aug.get("mosaic", 1.0) > 0
        self.mosaic_open.value = 0
        return was_open

    def _loader(self, split: str, train: bool) -> DataLoader:
        ds = SegDataset(
            self.records[split] or self.records["val"],
            self.imgsz,
            augment=train,
            aug=self.aug,
            mosaic_open=self.mosaic_open if train else None,
            classes=self.classes,
        )
        if split == "val" and self._fitting():
            ds = Subset(ds, self.val_indices())  # meta["index"] stays the index in records["val"]
        return DataLoader(
            ds,
            batch_size=self.batch_size,
            shuffle=train,
            drop_last=train and len(ds) > self.batch_size,
            num_workers=self.num_workers,
            persistent_workers=self.num_workers > 0,
            collate_fn=collate_seg,
        )

    def _fitting(self) -> bool:
        trainer = getattr(self, "trainer", None)
        return trainer is not None and trainer.state.fn == TrainerFn.FITTING

    def train_dataloader(self) -> DataLoader:
        return self._loader("train", True)

    def val_dataloader(self) -> DataLoader:
        return self._loader("val", False)

    def test_dataloader(self) -> DataLoader:
        return self._loader("test", False)
