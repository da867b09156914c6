"""LR/HR image pairs for super-resolution training: a Dataset of random patches, one of whole images, a DataModule.

Two sources:

* ``pairs``  -- synthetic scenes ``<root>/scene_XXXXXX/{rgb_lr.png, rgb.png}`` listed by ``<root>/splits/{split}.txt``.
  ``lr_source=file`` reads the generator's ``rgb_lr.png``; ``lr_source=degrade`` re-makes the LR from ``rgb.png`` at
  load time with this module's degradation range (``blur_sigma``, ``noise_sigma``, ``clean_fraction``), so a model
  can be trained on a range that includes the clean image (``experiment=sr_default``).
* ``folder`` -- ANY folder of images (searched recursively). Each image is the HR; its LR is made once at load time
  by the same degradation as the generator (Gaussian blur -> area downscale by k -> Gaussian noise), seeded per image,
  so validation and test pairs are reproducible. The folder is split 7:2:1 by a seeded permutation.

The degradation of one image is drawn from its own seed: with probability ``clean_fraction`` it is the clean x k
area downscale (blur 0, noise 0), else blur sigma and noise std are uniform draws from their ranges.

Items are RGB float tensors in [0, 1]; the LightningModule picks the Y channel itself when it works on Y.
Bad input: files that are not images are skipped and reported in one summary warning; grayscale, 16-bit and
alpha images are converted to 8-bit RGB; images smaller than a patch are reflect-padded (and counted).
"""

from __future__ import annotations

import logging
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import albumentations as A
import cv2
import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset

from datasets.errors import ConfigError, DataError
from datasets.splits import make_splits, split_files_digest
from datasets.sr_textures import procedural_textures, soften

log = logging.getLogger(__name__)

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp"}
LR_SOURCES = ("file", "degrade")


# --------------------------------------------------------------------------- image I/O and degradation
def load_rgb(path: Path) -> np.ndarray | None:
    """8-bit RGB (H, W, 3) from any image file OpenCV reads; gray/alpha/16-bit converted; None if unreadable."""
    try:
        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    except cv2.error:  # a header declaring more than CV_IO_MAX_IMAGE_PIXELS (a decompression bomb): unreadable
        return None
    if img is None or img.size == 0:
        return None
    if img.dtype == np.uint16:
        img = (img / 257.0).round().astype(np.uint8)
    elif img.dtype != np.uint8:
        img = cv2.normalize(img.astype(np.float32), None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    if img.ndim == 2 or img.shape[2] == 1:
        return cv2.cvtColor(img.reshape(img.shape[:2]), cv2.COLOR_GRAY2RGB)
    if img.shape[2] == 4:
        return cv2.cvtColor(img, cv2.COLOR_BGRA2RGB)
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def _float_or_range(value):
    """A config value that is a float or a [low, high] range, as a float or a tuple of two floats."""
    return float(value) if isinstance(value, (int, float)) else tuple(map(float, value))


def _draw(value, rng: np.random.Generator) -> float:
    """A float, or a uniform draw from a [low, high] range."""
    if isinstance(value, (int, float)):
        return float(value)
    low, high = (float(v) for v in value)
    return float(rng.uniform(low, high))


def degrade(
    hr: np.ndarray, scale: int, blur_sigma, noise_sigma, seed: int, clean_fraction: float = 0.0
) -> np.ndarray:
    """HR uint8 (kH, kW, 3) -> LR uint8 (H, W, 3) as the generator's ``sim_datagen.labels.degrade_lr`` does it:
    Gaussian blur (sigma in HR pixels), area downscale by k, additive Gaussian noise (0..255 units).
    ``blur_sigma`` / ``noise_sigma`` are floats or [low, high] ranges drawn per image; with probability
    ``clean_fraction`` the image gets no blur and no noise (the clean x k downscale)."""
    rng = np.random.default_rng(seed)
    clean = clean_fraction > 0 and rng.random() < clean_fraction
    sigma, std = _draw(blur_sigma, rng), _draw(noise_sigma, rng)
    if clean:
        sigma = std = 0.0
    img = hr
    if sigma > 0:
        img = cv2.GaussianBlur(img, (0, 0), sigma)
    img = cv2.resize(img, (hr.shape[1] // scale, hr.shape[0] // scale), interpolation=cv2.INTER_AREA)
    if std > 0:
        img = np.clip(img + rng.normal(0.0, std, img.shape), 0, 255).astype(np.uint8)
    return img


def crop_to_multiple(hr: np.ndarray, scale: int) -> np.ndarray:
    h, w = hr.shape[:2]
    return hr[: h - h % scale, : w - w % scale]


@dataclass
class LoadReport:
    """What happened to the files of one split; ``warn()`` prints it as ONE summary line."""

    split: str
    skipped: list[str] = field(default_factory=list)
    converted: int = 0
    padded: int = 0

    def warn(self) -> None:
        parts = []
        if self.skipped:
            shown = ", ".join(self.skipped[:5]) + (
                f" (+{len(self.skipped) - 5} more)" if len(self.skipped) > 5 else ""
            )
            parts.append(f"skipped {len(self.skipped)} unreadable/mismatched file(s): {shown}")
        if self.padded:
            parts.append(f"reflect-padded {self.padded} image(s) smaller than a patch")
        if parts:
            warnings.warn(f"SR data [{self.split}]: " + "; ".join(parts), stacklevel=2)


def read_split(root: Path, split: str) -> list[Path]:
    """Scene folders listed in ``root/splits/<split>.txt`` (ids ``scene_000123``, ``000123`` or ``123``)."""
    split_file = root / "splits" / f"{split}.txt"
    if not split_file.exists():
        raise DataError(
            f"{split_file} not found: the 'pairs' source needs splits/{{train,val,test}}.txt under {root}"
        )
    scenes = []
    for line in split_file.read_text().splitlines():
        sid = line.strip()
        if not sid or sid.startswith("#"):
            continue
        candidates = [root / sid, root / f"scene_{sid}"]
        if sid.isdigit():
            candidates.append(root / f"scene_{int(sid):06d}")
        scenes.append(next((c for c in candidates if c.is_dir()), candidates[0]))
    return scenes


def image_seed(seed: int, name: str) -> int:
    """The per-image degradation seed: the data seed and the image's name (stable across splits and runs)."""
    return int(seed) * 1_000_003 + sum(map(ord, name))


def soften_hr(hr: np.ndarray, seed: int, fraction: float, sigma) -> np.ndarray:
    """With probability ``fraction`` (drawn from ``seed``) the HR blurred by a Gaussian of sigma in ``sigma`` (HR
    pixels), else ``hr`` itself. Not in the paper: the rendered scenes' edges are steps, a photograph's are ramps
    (scikit-image's ``brick``: its mortar edges rise over ~4 HR pixels), and a model that has only seen steps turns
    every ramp in a clean input into one. The softened image is the HR *target* (its LR is made from it), so the
    model learns that a ramp wider than the degradation's blur can be the truth."""
    if fraction <= 0 or np.random.default_rng([int(seed), 3]).random() >= fraction:
        return hr
    return soften(hr, seed, (sigma, sigma) if isinstance(sigma, (int, float)) else tuple(sigma))


def load_scene_pairs(
    root: Path, split: str, scale: int, degradation: dict | None = None
) -> tuple[list[tuple[np.ndarray, np.ndarray]], LoadReport]:
    """(LR, HR) of the split's scenes: the generator's ``rgb_lr.png``, or with ``degradation`` (keys
    ``blur_sigma``, ``noise_sigma``, ``clean_fraction``, ``seed``, optional ``hr_soft_fraction`` /
    ``hr_soft_sigma``: :func:`soften_hr` before the degradation) an LR re-made from ``rgb.png``."""
    report = LoadReport(split)
    pairs = []
    for scene in read_split(root, split):
        hr = load_rgb(scene / "rgb.png")
        if degradation is None:
            lr = load_rgb(scene / "rgb_lr.png")
        elif hr is None or min(hr.shape[:2]) < scale:
            lr = None
        else:
            d, seed = degradation, image_seed(degradation["seed"], scene.name)
            hr = crop_to_multiple(hr, scale)
            if d.get("hr_soft_fraction"):
                hr = soften_hr(hr, seed, d["hr_soft_fraction"], d["hr_soft_sigma"])
            lr = degrade(hr, scale, d["blur_sigma"], d["noise_sigma"], seed, d["clean_fraction"])
        if lr is None or hr is None:
            what = "rgb.png" if degradation is not None else "rgb_lr.png/rgb.png"
            report.skipped.append(f"{scene.name} ({what} missing or unreadable)")
            continue
        if hr.shape[:2] != (lr.shape[0] * scale, lr.shape[1] * scale):
            report.skipped.append(
                f"{scene.name} (rgb.png {hr.shape[1]}x{hr.shape[0]} is not x{scale} of rgb_lr.png)"
            )
            continue
        pairs.append((lr, hr))
    return pairs, report


def list_folder_images(root: Path) -> tuple[list[Path], list[str]]:
    """Sorted image files under ``root`` and the names of the other files (skipped)."""
    files = sorted(p for p in root.rglob("*") if p.is_file() and not p.name.startswith("."))
    images = [p for p in files if p.suffix.lower() in IMAGE_SUFFIXES]
    others = [str(p.relative_to(root)) for p in files if p.suffix.lower() not in IMAGE_SUFFIXES]
    return images, others


def split_folder(images: list[Path], root: Path, seed: int) -> dict[str, list[Path]]:
    """The project's seeded 7:2:1 split (``datasets.splits.make_splits``) of the image paths relative to ``root``;
    a folder too small to give every split an image (a smoke-test folder) uses all images for every split."""
    by_id = {str(p.relative_to(root)): p for p in images}
    splits = make_splits(by_id, seed=seed)
    if any(not v for v in splits.values()):
        return {"train": images, "val": images, "test": images}
    return {k: [by_id[i] for i in v] for k, v in splits.items()}


# --------------------------------------------------------------------------- datasets
def to_tensor(img: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(np.ascontiguousarray(img.transpose(2, 0, 1))).float().div_(255.0)


def pad_to(lr: np.ndarray, hr: np.ndarray, size: int, scale: int) -> tuple[np.ndarray, np.ndarray]:
    """Reflect-pad the pair so the LR is at least ``size`` x ``size``."""
    ph, pw = max(0, size - lr.shape[0]), max(0, size - lr.shape[1])
    if ph == 0 and pw == 0:
        return lr, hr
    lr = np.pad(lr, ((0, ph), (0, pw), (0, 0)), mode="reflect" if min(lr.shape[:2]) > 1 else "edge")
    hr = np.pad(
        hr, ((0, ph * scale), (0, pw * scale), (0, 0)), mode="reflect" if min(hr.shape[:2]) > 1 else "edge"
    )
    return lr, hr


class SRPatchDataset(Dataset):
    """Random aligned patches: LR (3, p, p) and HR (3, kp, kp), with the same flip/rot90 applied to both."""

    def __init__(
        self, pairs, scale: int, patch_size: int = 48, patches_per_image: int = 16, augment: bool = True
    ):
        self.scale, self.patch, self.per_image = scale, patch_size, patches_per_image
        self.pairs = [pad_to(lr, hr, patch_size, scale) for lr, hr in pairs]
        self.augment = (
            A.Compose(
                [A.HorizontalFlip(p=0.5), A.VerticalFlip(p=0.5), A.RandomRotate90(p=0.5)],
                additional_targets={"hr": "image"},
                is_check_shapes=False,  # LR and HR differ in size by design; D4 ops do not care
            )
            if augment
            else None
        )

    def __len__(self) -> int:
        return len(self.pairs) * self.per_image

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        lr, hr = self.pairs[i // self.per_image]
        p, k = self.patch, self.scale
        y = np.random.randint(0, lr.shape[0] - p + 1)
        x = np.random.randint(0, lr.shape[1] - p + 1)
        lr_patch = lr[y : y + p, x : x + p]
        hr_patch = hr[y * k : (y + p) * k, x * k : (x + p) * k]
        if self.augment is not None:
            out = self.augment(image=lr_patch, hr=hr_patch)
            lr_patch, hr_patch = out["image"], out["hr"]
        return {"lr": to_tensor(lr_patch), "hr": to_tensor(hr_patch)}


class SRImageDataset(Dataset):
    """Whole LR (3, H, W) / HR (3, kH, kW) images for validation and test (batch size 1: sizes may differ)."""

    def __init__(self, pairs):
        self.pairs = pairs

    def __len__(self) -> int:
        return len(self.pairs)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        lr, hr = self.pairs[i]
        return {"lr": to_tensor(lr), "hr": to_tensor(hr), "index": i}


# --------------------------------------------------------------------------- DataModule
class SRDataModule(L.LightningDataModule):
    """LR/HR pairs from synthetic scenes (``source=pairs``) or any image folder (``source=folder``)."""

    def __init__(
        self,
        root: str,
        source: str = "pairs",
        scale: int = 2,
        patch_size: int = 48,
        patches_per_image: int = 16,
        batch_size: int = 16,
        num_workers: int = 0,
        augment: bool = True,
        blur_sigma=(0.5, 1.2),
        noise_sigma=(1.0, 4.0),
        max_val_images: int | None = None,
        seed: int = 0,
        lr_source: str = "file",
        clean_fraction: float = 0.0,
        texture_images: int = 0,
        texture_size: int = 192,
        texture_soft_fraction: float = 0.0,
        hr_soft_fraction: float = 0.0,
        hr_soft_sigma=(1.6, 3.0),
    ):
        super().__init__()
        if source not in ("pairs", "folder"):
            raise ConfigError(
                f"data.source={source!r}: use 'pairs' (synthetic scenes) or 'folder' (any images)"
            )
        if lr_source not in LR_SOURCES:
            raise ConfigError(
                f"data.lr_source={lr_source!r}: use 'file' (the generator's rgb_lr.png) or 'degrade' (re-made "
                "from rgb.png with data.blur_sigma / data.noise_sigma / data.clean_fraction)"
            )
        if not 0.0 <= float(clean_fraction) <= 1.0:
            raise ConfigError(f"data.clean_fraction={clean_fraction}: must be in [0, 1]")
        self.lr_source, self.clean_fraction = lr_source, float(clean_fraction)
        if int(texture_images) < 0 or int(texture_size) < 2 * int(scale):
            raise ConfigError(
                f"data.texture_images={texture_images} / data.texture_size={texture_size}: the count must be >= 0 "
                f"and the side >= 2 x data.scale"
            )
        if not 0.0 <= float(texture_soft_fraction) <= 1.0:
            raise ConfigError(f"data.texture_soft_fraction={texture_soft_fraction}: must be in [0, 1]")
        self.texture_images, self.texture_size = int(texture_images), int(texture_size)
        self.texture_soft_fraction = float(texture_soft_fraction)
        if not 0.0 <= float(hr_soft_fraction) <= 1.0:
            raise ConfigError(f"data.hr_soft_fraction={hr_soft_fraction}: must be in [0, 1]")
        if hr_soft_fraction and source == "pairs" and lr_source != "degrade":
            raise ConfigError(
                "data.hr_soft_fraction softens the HR before its LR is made: with data.source=pairs it needs "
                "data.lr_source=degrade"
            )
        self.hr_soft_fraction = float(hr_soft_fraction)
        self.hr_soft_sigma = _float_or_range(hr_soft_sigma)
        if int(scale) < 2:
            raise ConfigError(f"data.scale={scale}: the upscaling factor must be an integer >= 2")
        self.root, self.source, self.scale = Path(root), source, int(scale)
        self.patch_size, self.patches_per_image = int(patch_size), int(patches_per_image)
        self.batch_size, self.num_workers, self.augment = int(batch_size), int(num_workers), bool(augment)
        self.blur_sigma, self.noise_sigma = _float_or_range(blur_sigma), _float_or_range(noise_sigma)
        self.max_val_images, self.seed = max_val_images, int(seed)
        self.pairs: dict[str, list] = {}

    @property
    def data_version(self) -> str:
        """E.g. ``synth/v1 (pairs; splits train/val/test 416/119/59)``: the folder and the split sizes on disk."""
        if self.source == "pairs":
            sizes = []
            for split in ("train", "val", "test"):
                sizes.append(
                    str(len(read_split(self.root, split)))
                    if (self.root / "splits" / f"{split}.txt").exists()
                    else "-"
                )
            detail = f"pairs@{split_files_digest(self.root)}"
            if self.lr_source == "degrade":
                detail += f", LR re-made: {self.degradation_text}"
        else:
            images, _ = list_folder_images(self.root)
            sizes = [str(len(v)) for v in split_folder(images, self.root, self.seed).values()]
            detail = f"folder, degraded {self.degradation_text}"
        if self.texture_images:
            detail += f"; train + {self.texture_images} procedural textures {self.texture_size}px"
            if self.texture_soft_fraction:
                detail += f" ({self.texture_soft_fraction:g} softened)"
        return f"{self.root.parent.name}/{self.root.name} ({detail}; splits train/val/test {'/'.join(sizes)})"

    @property
    def degradation_text(self) -> str:
        text = f"blur={self.blur_sigma} noise={self.noise_sigma}"
        text += f" clean_fraction={self.clean_fraction}" if self.clean_fraction else ""
        if self.hr_soft_fraction:
            text += f" train HR softened {self.hr_soft_fraction:g} sigma={self.hr_soft_sigma}"
        return text

    @property
    def degradation(self) -> dict:
        return {
            "blur_sigma": self.blur_sigma,
            "noise_sigma": self.noise_sigma,
            "clean_fraction": self.clean_fraction,
            "seed": self.seed,
        }

    def load_split(self, split: str) -> list[tuple[np.ndarray, np.ndarray]]:
        if not self.root.is_dir():
            raise DataError(
                f"data.root={self.root} is not a folder; generate data (python -m sim_datagen) or point it at images"
            )
        if self.source == "pairs":
            degradation = self.degradation if self.lr_source == "degrade" else None
            if degradation is not None and split == "train" and self.hr_soft_fraction:
                degradation = {**degradation, "hr_soft_fraction": self.hr_soft_fraction,
                               "hr_soft_sigma": self.hr_soft_sigma}
            pairs, report = load_scene_pairs(self.root, split, self.scale, degradation)
        else:
            pairs, report = self._load_folder_split(split)
        report.padded = (
            sum(1 for lr, _ in pairs if min(lr.shape[:2]) < self.patch_size) if split == "train" else 0
        )
        report.warn()
        if not pairs:
            raise DataError(
                f"no usable LR/HR pairs for split '{split}' under {self.root} (see the warning above)"
            )
        return pairs

    def texture_pairs(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """(LR, HR) of ``texture_images`` procedural textures (``datasets.sr_textures``), each degraded with this
        module's range (blur, noise, clean_fraction) from its own seed; added to the TRAIN split only."""
        pairs = []
        textures = procedural_textures(self.texture_images, self.texture_size, self.seed, self.texture_soft_fraction)
        for i, hr in enumerate(textures):
            hr = crop_to_multiple(hr, self.scale)
            seed = image_seed(self.seed, f"texture_{i:05d}")
            pairs.append((degrade(hr, self.scale, self.blur_sigma, self.noise_sigma, seed, self.clean_fraction), hr))
        return pairs

    def _load_folder_split(self, split: str):
        images, others = list_folder_images(self.root)
        report = LoadReport(split, skipped=list(others))
        pairs = []
        for path in split_folder(images, self.root, self.seed)[split]:
            hr = load_rgb(path)
            if hr is None or min(hr.shape[:2]) < self.scale:
                report.skipped.append(str(path.relative_to(self.root)))
                continue
            hr = crop_to_multiple(hr, self.scale)
            seed = image_seed(self.seed, str(path.relative_to(self.root)))
            if split == "train":
                hr = soften_hr(hr, seed, self.hr_soft_fraction, self.hr_soft_sigma)
            lr = degrade(hr, self.scale, self.blur_sigma, self.noise_sigma, seed, self.clean_fraction)
            pairs.append((lr, hr))
        return pairs, report

    def setup(self, stage: str | None = None) -> None:
        wanted = {"fit": ("train", "val"), "validate": ("val",), "test": ("test",)}.get(
            stage, ("train", "val", "test")
        )
        for split in wanted:
            if split not in self.pairs:
                self.pairs[split] = self.load_split(split) + (self.texture_pairs() if split == "train" else [])
        if "val" in self.pairs and self.max_val_images:
            self.pairs["val"] = self.pairs["val"][: int(self.max_val_images)]

    def train_dataloader(self) -> DataLoader:
        ds = SRPatchDataset(
            self.pairs["train"], self.scale, self.patch_size, self.patches_per_image, self.augment
        )
        return DataLoader(
            ds, batch_size=self.batch_size, shuffle=True, num_workers=self.num_workers, drop_last=False
        )

    def val_dataloader(self) -> DataLoader:
        return DataLoader(SRImageDataset(self.pairs["val"]), batch_size=1, num_workers=self.num_workers)

    def test_dataloader(self) -> DataLoader:
        return DataLoader(SRImageDataset(self.pairs["test"]), batch_size=1, num_workers=self.num_workers)
