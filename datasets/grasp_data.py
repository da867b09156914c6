"""Grasp-detection data from the generator's scenes: labels from ``meta.json`` + LabelMe masks, datasets, DataModule.

Per scene, ``meta.json`` lists ``instances[*]`` with ``group_id`` and ``grasps[*]``; the instance mask is the union
of the LabelMe polygons with that ``group_id`` (``datasets.labelme``). A grasp is a **positive** when it is
``on_top`` and ``collision_free``; its rectangle is centre, angle, length = ``width_px``, height = ``jaw_size_px``.

Input forms (``form``): ``crop`` -- the paper's multi-stage input, one sample per target (instance) with at least one
positive, ``datasets.grasp_crop.isolate_target`` (``context_px`` > 0: the target in context, its neighbours kept near it and
its mask as an extra channel); ``scene`` -- the letterboxed full frame with every positive of
every instance. Targets (or, for ``scene``, scenes) without a positive are skipped and counted (``summary``).
Each sample is ``image`` (C, S, S) float32 (``datasets.grasp_crop.network_input``), the target maps
(``datasets.grasp_maps``), and ``grasps`` (G, 6) rows (cx, cy, angle, width, jaw, mode) for the rectangle metric.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset
from tqdm import tqdm

from datasets.errors import ConfigError, DataError
from datasets.grasp_crop import letterbox_scene, mask_center, network_input
from datasets.grasp_maps import GraspLabel, render_aga_maps, render_grconv_maps
from datasets.grasp_transforms import GraspAugConfig, apply_grasp_augment, build_grasp_augment
from datasets.labelme import load_labelme
from datasets.scene_io import grasp_labels_version, read_depth_png, read_meta, read_rgb_png
from datasets.splits import read_split, split_files_digest

log = logging.getLogger(__name__)
SPLITS = ("train", "val", "test")
PATCH_MARGIN = 2


def is_positive(g: dict) -> bool:
    return g.get("on_top") is True and g.get("collision_free") is True


def _check_flags(path: Path, meta: dict) -> None:
    """``on_top`` / ``collision_free`` must be booleans (a string "false" would read as a positive)."""
    for i, inst in enumerate(meta["instances"]):
        for k, g in enumerate(inst.get("grasps", [])):
            for key in ("on_top", "collision_free"):
                if key in g and not isinstance(g[key], bool):
                    raise DataError(f"{path}: instances[{i}].grasps[{k}].{key} must be true/false, "
                                    f"got {str(g[key])[:40]}")  # fmt: skip


def grasp_label(g: dict) -> GraspLabel:
    """A meta.json grasp -> GraspLabel (frame pixels); a missing field is a DataError naming it."""
    try:
        return GraspLabel(
            float(g["center_px"][0]), float(g["center_px"][1]), float(g["angle_rad"]), float(g["width_px"]),
            float(g["jaw_size_px"]), str(g.get("mode", "symmetric")),
        )  # fmt: skip
    except (KeyError, TypeError, IndexError) as err:
        raise DataError(f"grasp {g!r}: missing or malformed field ({err})") from err


@dataclass
class TargetRecord:
    """One instance of one scene; the target pixels are kept as a tight patch (everything else is fill), or, in
    the context form, the patch of its mask box grown by ``context_px`` with every pixel in it."""

    scene_dir: Path
    group_id: int
    cls: str
    positives: list[GraspLabel]  # frame pixels
    n_grasps: int
    center: tuple[int, int]  # mask box centre, frame pixels (the crop centre)
    origin: tuple[int, int] = (0, 0)  # frame pixel of patch[0, 0]
    patch: np.ndarray | None = None  # (h, w, 3) uint8, fill outside the mask (context form: all pixels)
    patch_mask: np.ndarray | None = None  # (h, w) bool
    patch_depth: np.ndarray | None = None  # (h, w) float32 m, NaN outside
    labels_version: int = 1  # datasets.scene_io.grasp_labels_version of its meta.json


@dataclass
class SplitSummary:
    split: str
    scenes: int = 0
    targets: int = 0
    kept: int = 0
    no_positive_targets: int = 0
    no_positive_scenes: int = 0
    bad: list[str] = field(default_factory=list)

    def line(self) -> str:
        s = (
            f"grasp data [{self.split}]: {self.scenes} scenes, {self.targets} targets, {self.kept} samples; skipped "
            f"{self.no_positive_targets} targets and {self.no_positive_scenes} scenes with no positive grasp"
        )
        if self.bad:
            s += f"; {len(self.bad)} unreadable scene(s): " + "; ".join(self.bad[:3])
        return s


def read_depth_m(path: Path, expect_hw: tuple[int, int] | None = None) -> np.ndarray:
    """depth.png (uint16 mm, 0 = invalid) -> float32 metres with NaN (``datasets.scene_io.read_depth_png``: a
    missing, truncated, 8-bit or wrong-size map is a DataError naming the file; an all-zero map warns)."""
    return read_depth_png(path, expect_hw)


MIN_IMAGE_SIDE = 16  # px: a smaller "image" (e.g. 1x1) cannot hold a grasp rectangle


def read_rgb(path: Path, expect_hw: tuple[int, int] | None = None) -> np.ndarray:
    """An 8-bit colour PNG -> (H, W, 3) uint8 RGB (``datasets.scene_io.read_rgb_png``); a DataError naming the
    file when it is missing, unreadable, not 8-bit RGB, not ``expect_hw`` or under MIN_IMAGE_SIDE pixels a side."""
    img = read_rgb_png(path, expect_hw)
    if min(img.shape[:2]) < MIN_IMAGE_SIDE:
        raise DataError(f"{path}: a {img.shape[1]}x{img.shape[0]} image is too small for grasp data "
                        f"(under {MIN_IMAGE_SIDE} px a side)")  # fmt: skip
    return img


def scene_targets(
    scene_dir: Path, with_pixels: bool = True, depth: bool = False, context_px: int = 0
) -> list[TargetRecord]:
    """Every instance of a scene with a visible mask, positives first-class; pixels cut out when ``with_pixels``
    (the mask's pixels, or with ``context_px`` > 0 every pixel of its box grown by ``context_px``)."""
    scene_dir = Path(scene_dir)
    meta_path = scene_dir / "meta.json"
    if not meta_path.is_file():
        raise DataError(f"{meta_path} not found: a grasp scene needs meta.json (written by sim_datagen)")
    meta = read_meta(meta_path)  # every field checked: finite numbers, types, shapes (names the field)
    _check_flags(meta_path, meta)
    instances = meta["instances"]
    hw = (meta["height"], meta["width"])
    lm_path = scene_dir / f"{scene_dir.name}.json"
    sample = load_labelme(lm_path, class_map=sorted({i["class"] for i in instances}), load_image=False)
    if (sample.height, sample.width) != hw:
        raise DataError(f"{lm_path}: LabelMe size {sample.width}x{sample.height} is not meta.json's "
                        f"{hw[1]}x{hw[0]}; the files belong to different scenes")  # fmt: skip
    masks = {gid: m for gid, m in zip(sample.group_ids, sample.masks)}
    rgb = read_rgb(scene_dir / "rgb.png", hw) if with_pixels else None
    dep = read_depth_m(scene_dir / "depth.png", hw) if (with_pixels and depth) else None
    out = []
    for inst in instances:
        mask = masks.get(inst["group_id"])
        if mask is None or not mask.any():
            continue
        grasps = inst.get("grasps", [])
        rec = TargetRecord(
            scene_dir=scene_dir, group_id=int(inst["group_id"]), cls=str(inst["class"]),
            positives=[grasp_label(g) for g in grasps if is_positive(g)], n_grasps=len(grasps),
            center=mask_center(mask), labels_version=grasp_labels_version(meta),
        )  # fmt: skip
        if with_pixels:
            ys, xs = np.nonzero(mask)
            h, w = mask.shape
            margin = max(int(context_px), PATCH_MARGIN)
            x0, y0 = max(xs.min() - margin, 0), max(ys.min() - margin, 0)
            x1, y1 = min(xs.max() + margin + 1, w), min(ys.max() + margin + 1, h)
            m = mask[y0:y1, x0:x1]
            keep = np.ones_like(m) if context_px > 0 else m
            rec.origin, rec.patch_mask = (int(x0), int(y0)), m.copy()
            rec.patch = np.where(keep[..., None], rgb[y0:y1, x0:x1], 0).astype(np.uint8)
            if dep is not None:
                rec.patch_depth = np.where(keep, dep[y0:y1, x0:x1], np.nan).astype(np.float32)
        out.append(rec)
    return out


def scene_dirs(root: Path, split: str) -> list[Path]:
    return [root / sid for sid in read_split(root, split)]


class GraspDataset(Dataset):
    """``form=crop``: one item per TargetRecord; ``form=scene``: one item per scene (a list of its records)."""

    def __init__(
        self, items: list, form: str = "crop", size: int = 320, fill: int = 0, depth: bool = False,
        augment: bool = False, aug: dict | None = None, target_maps: str = "aga", maps: dict | None = None,
        seed: int = 0, context_px: int = 0,
    ):  # fmt: skip
        self.items, self.form, self.size, self.fill, self.depth = items, form, int(size), int(fill), bool(depth)
        self.context_px = int(context_px) if form == "crop" else 0
        self.augment, self.target_maps, self.maps = augment, target_maps, dict(maps or {})
        self.aug_cfg = GraspAugConfig(**(aug or {}))
        self.aug = build_grasp_augment(self.aug_cfg, fill) if augment else None
        self.rng = np.random.default_rng(seed)

    def __len__(self) -> int:
        return len(self.items)

    def canvas(self, i: int, jitter: tuple[int, int] = (0, 0)):
        """(image uint8 (S, S, 3), mask (S, S) bool, grasps in canvas pixels, depth or None) of item ``i``."""
        return self._canvas(i, jitter)[:4]

    def _canvas(self, i: int, jitter: tuple[int, int] = (0, 0)):
        """``canvas`` + the (S, S) bool region taken from the frame (the rest is fill)."""
        s = self.size
        if self.form == "crop":
            r: TargetRecord = self.items[i]
            ox, oy = r.center[0] - s // 2 + jitter[0], r.center[1] - s // 2 + jitter[1]
            img = np.full((s, s, 3), self.fill, np.uint8)
            mask = np.zeros((s, s), bool)
            dep = np.full((s, s), np.nan, np.float32) if self.depth else None
            kept = np.zeros((s, s), bool)
            ph, pw = r.patch_mask.shape
            x0, y0 = r.origin[0] - ox, r.origin[1] - oy
            sx0, sy0, sx1, sy1 = max(-x0, 0), max(-y0, 0), min(pw, s - x0), min(ph, s - y0)
            if sx1 > sx0 and sy1 > sy0:
                m = r.patch_mask[sy0:sy1, sx0:sx1]
                keep = np.ones_like(m) if self.context_px else m
                win = (slice(y0 + sy0, y0 + sy1), slice(x0 + sx0, x0 + sx1))
                img[win][keep] = r.patch[sy0:sy1, sx0:sx1][keep]
                mask[win] = m
                kept[win] = keep
                if dep is not None and r.patch_depth is not None:
                    dep[win][keep] = r.patch_depth[sy0:sy1, sx0:sx1][keep]
            grasps = [GraspLabel(g.cx - ox, g.cy - oy, g.angle, g.width, g.jaw, g.mode) for g in r.positives]
            return img, mask, grasps, dep, kept
        recs: list[TargetRecord] = self.items[i]
        scene_dir = recs[0].scene_dir
        rgb = read_rgb(scene_dir / "rgb.png")
        d = read_depth_m(scene_dir / "depth.png", rgb.shape[:2]) if self.depth else None
        lb = letterbox_scene(rgb, s, depth=d, fill=self.fill)
        img, k, (px, py) = lb[:3]
        dep = lb[3] if self.depth else None
        mask = np.zeros((s, s), bool)
        mask[py : s - py, px : s - px] = True
        grasps = [
            GraspLabel(g.cx * k + px, g.cy * k + py, g.angle, g.width * k, g.jaw * k, g.mode)
            for r in recs
            for g in r.positives
        ]
        return img, mask, grasps, dep, mask

    def __getitem__(self, i: int) -> dict:
        jit = (0, 0)
        if self.augment and self.form == "crop" and self.aug_cfg.jitter_px:
            jit = tuple(int(v) for v in self.rng.integers(-self.aug_cfg.jitter_px, self.aug_cfg.jitter_px + 1, 2))
        img, mask, grasps, dep, kept = self._canvas(i, jit)
        if self.aug is not None:  # the context form keeps its context through the warp (not only the mask)
            img, mask, grasps, dep = apply_grasp_augment(
                self.aug, img, mask, grasps, dep, self.fill, keep=kept if self.context_px else None
            )
        hw = (self.size, self.size)
        if self.target_maps == "grconv":
            maps = render_grconv_maps(grasps, hw, self.maps.get("grconv_width_clip", 150.0))
        else:
            maps = render_aga_maps(grasps, hw, **{k: v for k, v in self.maps.items() if not k.startswith("grconv_")})
        item = {k: torch.from_numpy(v) for k, v in maps.items()}
        item["image"] = torch.from_numpy(
            network_input(img, dep if self.depth else None, mask if self.context_px else None)
        )
        item["grasps"] = torch.tensor([g.as_row() for g in grasps], dtype=torch.float32).reshape(-1, 6)
        item["index"] = i
        return item


def collate_grasp(items: list[dict]) -> dict:
    """Stack the maps; pad ``grasps`` to (B, Gmax, 6) with ``n_grasps`` (B,)."""
    out = {k: torch.stack([it[k] for it in items]) for k in items[0] if k not in ("grasps", "index")}
    n = torch.tensor([len(it["grasps"]) for it in items])
    g = torch.zeros(len(items), max(int(n.max()), 1), 6)
    for b, it in enumerate(items):
        g[b, : len(it["grasps"])] = it["grasps"]
    out["grasps"], out["n_grasps"] = g, n
    out["index"] = torch.tensor([it["index"] for it in items])
    return out


class GraspDataModule(L.LightningDataModule):
    """Scenes of ``root`` (``splits/{train,val,test}.txt``) -> grasp samples in the chosen input form."""

    def __init__(
        self, root: str, form: str = "crop", size: int = 320, fill: int = 0, depth: bool = False,
        batch_size: int = 8, num_workers: int = 1, target_maps: str = "aga", maps: dict | None = None,
        aug: dict | None = None, limit_scenes: dict | int | None = None, seed: int = 0, context_px: int = 0,
    ):  # fmt: skip
        super().__init__()
        if form not in ("crop", "scene"):
            raise ConfigError(f"data.form={form!r}: choose crop (isolated target) or scene (letterboxed frame)")
        if target_maps not in ("aga", "grconv"):
            raise ConfigError(f"data.target_maps={target_maps!r}: choose aga (AFFGA-Net) or grconv (GR-ConvNet)")
        if int(context_px) < 0:
            raise ConfigError(f"data.context_px={context_px} must be >= 0 (0: the paper's masked crop)")
        if int(size) % 16:
            raise ConfigError(f"data.size={size} must be a multiple of 16 (output stride)")
        self.root = Path(root) if root else None
        self.form, self.size, self.fill, self.depth = form, int(size), int(fill), bool(depth)
        self.context_px = int(context_px) if form == "crop" else 0
        self.batch_size, self.num_workers, self.seed = int(batch_size), int(num_workers), int(seed)
        self.target_maps, self.maps, self.aug = target_maps, dict(maps or {}), dict(aug or {})
        self.limit_scenes = limit_scenes
        self.items: dict[str, list] = {}
        self.summaries: dict[str, SplitSummary] = {}

    @property
    def data_version(self) -> str:
        if self.root is None:
            return ""
        counts = ",".join(f"{k}={len(v)}" for k, v in self.items.items())
        form = f"{self.form}+context{self.context_px}" if self.context_px else self.form
        recs = [r for v in self.items.values() for it in v for r in (it if isinstance(it, list) else [it])]
        labels = "+".join(f"v{k}" for k in sorted({r.labels_version for r in recs})) or "v?"
        return (f"{self.root.parent.name}/{self.root.name}@{split_files_digest(self.root)} ({form}: {counts}; "
                f"grasp labels {labels})")

    def _limit(self, split: str) -> int | None:
        lim = self.limit_scenes
        if isinstance(lim, dict) or hasattr(lim, "get"):
            lim = lim.get(split)
        return int(lim) if lim else None

    def load_split(self, split: str) -> tuple[list, SplitSummary]:
        if self.root is None or not self.root.is_dir():
            raise DataError(f"data.root={self.root}: no such folder; generate scenes with python -m sim_datagen")
        dirs = scene_dirs(self.root, split)
        if self._limit(split):
            dirs = dirs[: self._limit(split)]
        summ, items = SplitSummary(split, scenes=len(dirs)), []
        for d in tqdm(dirs, desc=f"grasp data {split}", unit="scene", disable=None, leave=False):
            try:
                recs = scene_targets(d, with_pixels=self.form == "crop", depth=self.depth, context_px=self.context_px)
            except DataError as err:
                summ.bad.append(str(err))
                continue
            except Exception as err:  # noqa: BLE001 - a reader bug must not stop the other scenes either
                summ.bad.append(f"{d}: unexpected {type(err).__name__} while reading it ({str(err)[:160]}); please report")
                continue
            summ.targets += len(recs)
            pos = [r for r in recs if r.positives]
            summ.no_positive_targets += len(recs) - len(pos)
            summ.no_positive_scenes += not pos
            if self.form == "crop":
                items += pos
            elif pos:
                items.append(recs)
        summ.kept = len(items)
        return items, summ

    # Loaded splits shared by the data modules of one process when a caller that trains many runs on the same data
    # (the Table 3 study) turns it on; keyed by root, split, form, depth and the scene limit.
    keep_loaded: bool = False
    _loaded: dict = {}

    def setup(self, stage: str | None = None) -> None:
        if self.items:
            return
        for split in SPLITS:
            key = (str(self.root), split, self.form, self.depth, self.context_px, self._limit(split))
            if GraspDataModule.keep_loaded and key in GraspDataModule._loaded:
                self.items[split], self.summaries[split] = GraspDataModule._loaded[key]
            else:
                self.items[split], self.summaries[split] = self.load_split(split)
                if GraspDataModule.keep_loaded:
                    GraspDataModule._loaded[key] = (self.items[split], self.summaries[split])
            log.info(self.summaries[split].line())
            print(self.summaries[split].line())
        if not self.items["train"]:
            raise DataError(f"{self.root}: no training sample with a positive grasp")

    def dataset(self, split: str, train: bool = False) -> GraspDataset:
        return GraspDataset(
            self.items[split], self.form, self.size, self.fill, self.depth, augment=train, aug=self.aug,
            target_maps=self.target_maps, maps=self.maps, seed=self.seed, context_px=self.context_px,
        )  # fmt: skip

    def _loader(self, split: str, train: bool) -> DataLoader:
        ds = self.dataset(split, train)
        return DataLoader(
            ds, batch_size=self.batch_size, shuffle=train, drop_last=train and len(ds) > self.batch_size,
            num_workers=self.num_workers, persistent_workers=self.num_workers > 0, collate_fn=collate_grasp,
            worker_init_fn=_seed_worker,
        )  # fmt: skip

    def train_dataloader(self) -> DataLoader:
        return self._loader("train", True)

    def val_dataloader(self) -> DataLoader:
        return self._loader("val", False)

    def test_dataloader(self) -> DataLoader:
        return self._loader("test", False)


def _seed_worker(worker_id: int) -> None:
    info = torch.utils.data.get_worker_info()
    if info is not None:
        info.dataset.rng = np.random.default_rng(torch.initial_seed() % 2**32)
