"""Does the SR model hurt another camera? Natural photographs (not rendered scenes) scored against bicubic under
several degradations (``report.natural`` of ``report=super_resolution``):

- ``generator``: the generator's own LR (blur sigma [0.5, 1.2] -> area downscale -> noise [1, 4], as
  ``conf/datagen.yaml`` ``lowres``), drawn per photo from a fixed seed;
- ``clean``: a clean x k area downscale (no blur, no noise): what a sharp camera's low-res stream looks like.

The photos are scikit-image's bundled sample photographs (``skimage.data``, no download), or every image under
``report.natural.folder``. Each HR is cropped to a multiple of k, its LR made by ``datasets.sr_data.degrade``;
PSNR / SSIM on Y with a k-pixel border (``evaluation.sr_metrics``), the gain over bicubic per photo, and how many
photos got worse (PSNR below bicubic's).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from datasets.errors import ConfigError, DataError
from datasets.sr_data import crop_to_multiple, degrade, image_seed, list_folder_images, load_rgb
from evaluation.sr_metrics import psnr_ssim_y

# name -> (skimage.data function, index into its result when it returns a tuple)
SKIMAGE_PHOTOS = {
    "astronaut": ("astronaut", None),
    "chelsea": ("chelsea", None),
    "coffee": ("coffee", None),
    "rocket": ("rocket", None),
    "camera": ("camera", None),
    "brick": ("brick", None),
    "grass": ("grass", None),
    "motorcycle": ("stereo_motorcycle", 0),
    "moon": ("moon", None),
    "gravel": ("gravel", None),
    "hubble_deep_field": ("hubble_deep_field", None),
}


def _as_rgb(img: np.ndarray) -> np.ndarray:
    img = np.asarray(img)
    if img.dtype != np.uint8:
        img = (img.astype(np.float64) * (255.0 if img.max() <= 1 else 1.0)).clip(0, 255).astype(np.uint8)
    if img.ndim == 2:
        img = np.repeat(img[..., None], 3, axis=2)
    return np.ascontiguousarray(img[..., :3])


def load_photos(names=None, folder: str | None = None) -> list[tuple[str, np.ndarray]]:
    """(name, RGB uint8) of the named skimage sample photos, or of every image under ``folder``."""
    if folder:
        root = Path(str(folder))
        if not root.is_dir():
            raise DataError(f"report.natural.folder={root} is not a folder of images")
        images, _ = list_folder_images(root)
        photos = [(str(p.relative_to(root)), load_rgb(p)) for p in images]
        photos = [(n, im) for n, im in photos if im is not None]
        if not photos:
            raise DataError(f"report.natural.folder={root}: no readable image")
        return photos
    import skimage.data

    photos = []
    for name in names or []:
        if name not in SKIMAGE_PHOTOS:
            raise ConfigError(
                f"report.natural.images: {name!r} is not one of {sorted(SKIMAGE_PHOTOS)} (or set report.natural.folder)"
            )
        fn, index = SKIMAGE_PHOTOS[name]
        img = getattr(skimage.data, fn)()
        photos.append((name, _as_rgb(img[index] if index is not None else img)))
    if not photos:
        raise ConfigError("report.natural.images is empty; name skimage photos or set report.natural.folder")
    return photos


def score_photos(methods: dict, photos, degradations: dict, scale: int, seed: int = 0) -> dict:
    """Per degradation and method: per-photo PSNR/SSIM-Y, means, gain over bicubic, photos worse than bicubic.

    ``methods``: name -> callable(LR RGB uint8) -> SR RGB uint8 of k x the size."""
    out = {}
    for dname, d in degradations.items():
        rows = {"Bicubic": [], **{m: [] for m in methods}}
        for pname, photo in photos:
            hr = crop_to_multiple(photo, scale)
            lr = degrade(
                hr,
                scale,
                d.get("blur_sigma", 0.0),
                d.get("noise_sigma", 0.0),
                image_seed(seed, f"{dname}/{pname}"),
                float(d.get("clean_fraction", 0.0)),
            )
            bic = cv2.resize(lr, (hr.shape[1], hr.shape[0]), interpolation=cv2.INTER_CUBIC)
            rows["Bicubic"].append(psnr_ssim_y(bic, hr, scale))
            for m, fn in methods.items():
                rows[m].append(psnr_ssim_y(fn(lr), hr, scale))
        base = np.array([p for p, _ in rows["Bicubic"]])
        base_ssim = np.array([s for _, s in rows["Bicubic"]])
        res = {}
        for m, vals in rows.items():
            psnr, ssim = np.array([p for p, _ in vals]), np.array([s for _, s in vals])
            res[m] = {
                "psnr": float(psnr.mean()),
                "ssim": float(ssim.mean()),
                "psnr_gain": float((psnr - base).mean()),
                "ssim_gain": float((ssim - base_ssim).mean()),
                "worse": int((psnr < base).sum()),
                "per_photo_gain": {n: round(float(g), 3) for (n, _), g in zip(photos, psnr - base)},
            }
        out[dname] = {"degradation": dict(d), "n": len(photos), "methods": res}
    return out


def natural_section(result: dict, names: list[str]) -> list[str]:
    """Markdown: one table per degradation, then the per-photo PSNR gains."""
    lines = ["## Natural photographs: bicubic vs SR under each degradation", ""]
    lines.append(f"Photos: {', '.join(names)}. PSNR / SSIM on Y, border = scale; *worse* = photos below bicubic.")
    lines.append("")
    for dname, r in result.items():
        d = r["degradation"]
        lines += [
            f"### `{dname}`: blur sigma {d.get('blur_sigma', 0.0)}, noise std {d.get('noise_sigma', 0.0)} ({r['n']} photos)",
            "",
            "| method | PSNR-Y (dB) | gain (dB) | SSIM-Y | SSIM gain | photos worse than bicubic |",
            "| --- | ---: | ---: | ---: | ---: | ---: |",
        ]
        for m, s in r["methods"].items():
            worse = "-" if m == "Bicubic" else f"{s['worse']} of {r['n']}"
            lines.append(
                f"| {m} | {s['psnr']:.2f} | {s['psnr_gain']:+.2f} | {s['ssim']:.4f} | {s['ssim_gain']:+.4f} | {worse} |"
            )
        lines.append("")
        for m, s in r["methods"].items():
            if m != "Bicubic":
                per = ", ".join(f"{n} {g:+.2f}" for n, g in s["per_photo_gain"].items())
                lines.append(f"- {m}, PSNR gain per photo: {per}")
        lines.append("")
    return lines


def natural_checks(result: dict, model: str = "Improved SRCNN") -> list[str]:
    """Target lines: the model beats bicubic (mean PSNR gain > 0) under every degradation."""
    checks = []
    for dname, r in result.items():
        s = r["methods"].get(model)
        if s is None:
            continue
        ok = s["psnr_gain"] > 0
        checks.append(
            f"- {model} beats bicubic on natural photos, `{dname}` degradation: {s['psnr_gain']:+.2f} dB, "
            f"SSIM {s['ssim_gain']:+.4f}, {s['worse']} of {r['n']} photos worse -> {'met' if ok else 'NOT met'}"
        )
    return checks
