"""Super-resolution image quality the usual way: PSNR and SSIM on the Y channel (ITU-R BT.601 studio range, as
MATLAB's rgb2ycbcr, via ``skimage.color.rgb2ycbcr``), with ``border`` = scale pixels cropped on each side.

PSNR and SSIM are ``skimage.metrics`` (SSIM with Wang et al.'s Gaussian window, sigma 1.5, population
covariance: the settings of the SR literature).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from skimage.color import rgb2ycbcr
from skimage.metrics import peak_signal_noise_ratio, structural_similarity


def y_channel(rgb: np.ndarray) -> np.ndarray:
    """RGB uint8 (H, W, 3) -> Y float64 in [16, 235]."""
    return rgb2ycbcr(rgb)[..., 0]


def crop_border(img: np.ndarray, border: int) -> np.ndarray:
    return img[border:-border, border:-border] if border > 0 else img


def psnr_ssim_y(sr: np.ndarray, hr: np.ndarray, border: int) -> tuple[float, float]:
    """(PSNR dB, SSIM) of two RGB uint8 images of the same size, on Y with ``border`` pixels cropped."""
    if sr.shape != hr.shape:
        raise ValueError(f"SR {sr.shape} and HR {hr.shape} differ in size")
    a, b = crop_border(y_channel(sr), border), crop_border(y_channel(hr), border)
    psnr = peak_signal_noise_ratio(b, a, data_range=255)
    ssim = structural_similarity(
        b, a, data_range=255, gaussian_weights=True, sigma=1.5, use_sample_covariance=False
    )
    return float(psnr), float(ssim)


@dataclass
class QualityAccumulator:
    """Per-image PSNR/SSIM of one method; ``summary()`` gives the means."""

    psnr: list[float] = field(default_factory=list)
    ssim: list[float] = field(default_factory=list)

    def add(self, sr: np.ndarray, hr: np.ndarray, border: int) -> tuple[float, float]:
        p, s = psnr_ssim_y(sr, hr, border)
        self.psnr.append(p)
        self.ssim.append(s)
        return p, s

    def summary(self) -> dict[str, float]:
        return {
            "psnr": float(np.mean(self.psnr)) if self.psnr else float("nan"),
            "ssim": float(np.mean(self.ssim)) if self.ssim else float("nan"),
            "psnr_std": float(np.std(self.psnr)) if self.psnr else float("nan"),
            "n": len(self.psnr),
        }
