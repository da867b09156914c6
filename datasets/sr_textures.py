"""Procedural texture images for super-resolution training: fine detail the rendered scenes never show.

The rendered tray scenes are smooth: flat box faces, soft shading, a few printed edges. A model trained only on them
learns that fine high-frequency content in its input is noise, and smooths it away; on a clean photograph of a fine
texture (scikit-image's ``brick``) the shipped default lost 3.98 dB to bicubic (issue 12). These images add that
content to the training set, generated from a seed (no download), so the model also sees clean inputs whose fine
detail is real. They are domain randomisation for SR, not a test set: the natural-photo report never sees them.

Each texture is one of four families, drawn per image, coloured from two random colours:

* ``fractal``  -- 1/f^beta noise (beta in [0.6, 2.2]): grain, stone, paper;
* ``bricks``   -- a running-bond grid of blocks with mortar lines and per-block grain;
* ``gratings`` -- a sum of 2-4 oriented sinusoids, periods down to 2.5 HR pixels (near the LR Nyquist limit);
* ``print``    -- lines of small text and thin rules, like the print on a drug box.

All are uint8 RGB (size, size, 3).
"""

from __future__ import annotations

import cv2
import numpy as np

FAMILIES = ("fractal", "bricks", "gratings", "print")
_FONTS = (
    cv2.FONT_HERSHEY_SIMPLEX,
    cv2.FONT_HERSHEY_PLAIN,
    cv2.FONT_HERSHEY_DUPLEX,
    cv2.FONT_HERSHEY_COMPLEX_SMALL,
)
_LETTERS = np.array(list("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789 -/.,%"))


def _normalise(field: np.ndarray) -> np.ndarray:
    low, high = np.percentile(field, (1, 99))
    return np.clip((field - low) / max(high - low, 1e-6), 0.0, 1.0)


def _fractal(size: int, rng: np.random.Generator) -> np.ndarray:
    beta = rng.uniform(0.6, 2.2)
    fy = np.fft.fftfreq(size)[:, None]
    fx = np.fft.rfftfreq(size)[None, :]
    radius = np.sqrt(fx**2 + fy**2)
    radius[0, 0] = 1.0
    spectrum = (rng.normal(size=radius.shape) + 1j * rng.normal(size=radius.shape)) / radius ** (
        beta / 2 + 0.5
    )
    spectrum[0, 0] = 0.0
    return _normalise(np.fft.irfft2(spectrum, s=(size, size)))


def _bricks(size: int, rng: np.random.Generator) -> np.ndarray:
    height = int(rng.integers(4, 24))
    width = int(height * rng.uniform(1.5, 3.5))
    mortar = int(rng.integers(1, max(2, height // 4) + 1))
    img = np.empty((size, size), np.float32)
    for row, y in enumerate(range(0, size, height)):
        offset = (row % 2) * width // 2
        for x in range(-offset, size, width):
            img[y : y + height, max(x, 0) : x + width] = rng.uniform(0.35, 1.0)
        img[y : y + mortar] = rng.uniform(0.0, 0.2)
        for x in range(-offset, size, width):
            if x >= 0:
                img[y : y + height, x : x + mortar] = rng.uniform(0.0, 0.2)
    grain = _fractal(size, rng) - 0.5
    return np.clip(img + rng.uniform(0.05, 0.35) * grain, 0.0, 1.0)


def _gratings(size: int, rng: np.random.Generator) -> np.ndarray:
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32)
    img = np.zeros((size, size), np.float32)
    for _ in range(int(rng.integers(2, 5))):
        period = rng.uniform(2.5, 24.0)
        angle = rng.uniform(0, np.pi)
        phase = rng.uniform(0, 2 * np.pi)
        wave = np.sin(2 * np.pi * (xx * np.cos(angle) + yy * np.sin(angle)) / period + phase)
        img += rng.uniform(0.3, 1.0) * (np.sign(wave) if rng.random() < 0.3 else wave)
    return _normalise(img)


def _print(size: int, rng: np.random.Generator) -> np.ndarray:
    img = np.full((size, size), int(rng.uniform(180, 255)), np.uint8)  # putText draws on 8-bit images only
    ink = int(rng.uniform(0, 80))
    y = int(rng.integers(2, 10))
    while y < size:
        scale = rng.uniform(0.25, 0.8)
        font = _FONTS[int(rng.integers(len(_FONTS)))]
        if rng.random() < 0.15:
            cv2.line(img, (0, y), (size, y), ink, int(rng.integers(1, 3)))
            y += int(rng.integers(3, 8))
            continue
        text = "".join(rng.choice(_LETTERS, size=int(rng.integers(8, 40))))
        (_, text_h), _ = cv2.getTextSize(text, font, scale, 1)
        y += text_h + int(rng.integers(1, 6))
        cv2.putText(img, text, (int(rng.integers(-20, 10)), y), font, scale, ink, 1, cv2.LINE_AA)
    return img.astype(np.float32) / 255.0


def _colourise(field: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Lerp between two random colours; a little per-channel field noise so channels are not copies."""
    dark, light = rng.uniform(0, 110, 3), rng.uniform(140, 255, 3)
    contrast = rng.uniform(0.3, 1.0)
    mid = (dark + light) / 2
    dark, light = mid + (dark - mid) * contrast, mid + (light - mid) * contrast
    rgb = dark[None, None, :] + field[..., None] * (light - dark)[None, None, :]
    return np.clip(rgb, 0, 255).round().astype(np.uint8)


def procedural_texture(size: int, seed: int, family: str | None = None) -> np.ndarray:
    """One uint8 RGB (size, size, 3) texture; ``family`` (one of FAMILIES) or drawn from the seed."""
    rng = np.random.default_rng(seed)
    family = family or FAMILIES[int(rng.integers(len(FAMILIES)))]
    if family not in FAMILIES:
        raise ValueError(f"texture family {family!r}: use one of {FAMILIES}")
    make = {"fractal": _fractal, "bricks": _bricks, "gratings": _gratings, "print": _print}[family]
    field = make(size, rng).astype(np.float32)
    if rng.random() < 0.5:  # rotate the whole field so the grids and text are not all axis-aligned
        centre = (size / 2, size / 2)
        matrix = cv2.getRotationMatrix2D(centre, float(rng.uniform(0, 180)), 1.0)
        field = cv2.warpAffine(
            field, matrix, (size, size), flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT
        )
    return _colourise(np.clip(field, 0, 1), rng)


def soften(texture: np.ndarray, seed: int, sigma=(0.6, 1.6)) -> np.ndarray:
    """The texture as a camera with a soft lens sees it: a Gaussian blur of sigma in ``sigma`` (HR pixels).

    Rendered edges and drawn textures are crisp; a photograph's are not (scikit-image's ``brick`` has soft mortar
    lines, and a model that has only seen crisp HR sharpens them: -3.7 dB against bicubic on the clean x2 case).
    A softened texture is the HR target as it is, so the model also learns that a soft edge in a clean input can
    be the truth."""
    rng = np.random.default_rng([int(seed), 1])
    return cv2.GaussianBlur(texture, (0, 0), float(rng.uniform(*sigma)))


def procedural_textures(n: int, size: int, seed: int, soft_fraction: float = 0.0) -> list[np.ndarray]:
    """``n`` textures, texture ``i`` from seed (seed, i): the same list on every run and machine.

    ``soft_fraction`` of them (drawn per texture from its own seed) are softened (:func:`soften`); the others are
    the same images as with ``soft_fraction=0``."""
    out = []
    for i in range(int(n)):
        tex_seed = int(seed) * 7_919 + 104_729 + i
        tex = procedural_texture(size, tex_seed)
        if soft_fraction > 0 and np.random.default_rng([tex_seed, 2]).random() < soft_fraction:
            tex = soften(tex, tex_seed)
        out.append(tex)
    return out
