"""Procedural package art: each class has a look (ground colour, accent stripes/band, printed name), and
each instance is a random variation of it (stripe layout, text placement, hue/brightness jitter, print noise).

The art is returned as the six faces of a MuJoCo cube texture, stacked in MuJoCo's face order
+x, -x, +y, -y, +z, -z (R, L, U, D, F, B), each ``tex_px`` square. A box face is drawn at its real aspect
ratio and squeezed into the square; the renderer stretches it back onto the face.
"""

from __future__ import annotations

import cv2
import numpy as np

from sim_datagen.catalog import DrugSpec

FONT = cv2.FONT_HERSHEY_SIMPLEX


def _jitter(colour, rng: np.random.Generator, amount: float = 12.0) -> tuple[int, int, int]:
    c = np.asarray(colour, float) + rng.normal(0.0, amount, 3)
    return tuple(int(v) for v in np.clip(c, 0, 255))


def _put_text_fit(
    img: np.ndarray, text: str, colour, rng: np.random.Generator, max_frac: float, thick: int
) -> None:
    """Print ``text`` as large as fits ``max_frac`` of the face width, at a jittered position."""
    h, w = img.shape[:2]
    (tw, th), _ = cv2.getTextSize(text, FONT, 1.0, thick)
    scale = min(max_frac * w / max(tw, 1), 0.45 * h / max(th, 1))
    (tw, th), _ = cv2.getTextSize(text, FONT, scale, thick)
    x = int((w - tw) / 2 + rng.uniform(-0.08, 0.08) * w)
    y = int((h + th) / 2 + rng.uniform(-0.15, 0.15) * h)
    cv2.putText(img, text, (x, y), FONT, scale, colour, thick, cv2.LINE_AA)


def _face(
    spec: DrugSpec, rng: np.random.Generator, wh: tuple[int, int], main: bool, look: dict
) -> np.ndarray:
    """One package face of size (w, h) pixels: ground, stripes, and (on main faces) the printed name."""
    w, h = wh
    img = np.empty((h, w, 3), np.uint8)
    img[:] = look["body"]
    # Stripes: a class-consistent layout with per-instance position/width jitter.
    for k in range(look["n_stripes"]):
        frac = (k + 1) / (look["n_stripes"] + 1) + rng.uniform(-0.05, 0.05)
        thick = max(2, int(look["stripe_frac"] * (h if look["horizontal"] else w)))
        if look["horizontal"]:
            y = int(frac * h)
            img[max(0, y - thick // 2) : y + thick // 2 + 1] = look["accent"]
        else:
            x = int(frac * w)
            img[:, max(0, x - thick // 2) : x + thick // 2 + 1] = look["accent"]
    if main:
        thick = max(1, min(w, h) // 40)
        _put_text_fit(img, spec.short, look["text"], rng, 0.55, thick + 1)
        small = img[int(0.72 * h) :]
        _put_text_fit(small, spec.name, look["text"], rng, 0.8, thick)
    return img


def _class_look(spec: DrugSpec, rng: np.random.Generator) -> dict:
    """Per-instance variation of the class look. The stripe count and direction are fixed by the class."""
    class_rng = np.random.default_rng(sum(ord(c) for c in spec.short))
    return {
        "body": _jitter(spec.body, rng, 6.0),
        "accent": _jitter(spec.accent, rng, 10.0),
        "text": _jitter(spec.text, rng, 8.0),
        "cap": _jitter(spec.cap if spec.cap is not None else spec.body, rng, 6.0),
        "n_stripes": int(class_rng.integers(1, 4)),
        "horizontal": bool(class_rng.integers(0, 2)),
        "stripe_frac": float(class_rng.uniform(0.05, 0.15) * rng.uniform(0.8, 1.2)),
    }


def package_texture(
    spec: DrugSpec,
    rng: np.random.Generator,
    tex_px: int = 96,
    hue_jitter_deg: float = 8.0,
    noise_std: float = 4.0,
) -> np.ndarray:
    """Six cube-texture faces (6*tex_px, tex_px, 3) uint8 RGB for one instance of ``spec``."""
    look = _class_look(spec, rng)
    hx, hy, hz = spec.half_extents_m
    base = 2 * tex_px  # draw at higher resolution, then squeeze to the square face

    def sized(a: float, b: float) -> tuple[int, int]:
        return (base, max(8, int(base * b / a))) if a >= b else (max(8, int(base * a / b)), base)

    faces = []
    if spec.shape == "box":
        # (+x,-x): y-z faces; (+y,-y): x-z faces; (+z,-z): the large x-y faces carrying the main print.
        dims = [
            (hy, hz, False),
            (hy, hz, False),
            (hx, hz, True),
            (hx, hz, True),
            (hx, hy, True),
            (hx, hy, True),
        ]
        for a, b, main in dims:
            faces.append(_face(spec, rng, sized(a, b), main, look))
    else:
        # Side faces of the cube map wrap the bottle label; the caps (+z,-z) are plain.
        for _ in range(4):
            faces.append(_face(spec, rng, sized(hx, hz), True, look))
        for _ in range(2):
            cap = np.empty((tex_px, tex_px, 3), np.uint8)
            cap[:] = look["cap"]
            faces.append(cap)
    faces = [cv2.resize(f, (tex_px, tex_px), interpolation=cv2.INTER_AREA) for f in faces]
    tex = np.concatenate(faces, axis=0)
    if hue_jitter_deg > 0:
        hsv = cv2.cvtColor(tex, cv2.COLOR_RGB2HSV_FULL).astype(np.int16)
        hsv[..., 0] = (hsv[..., 0] + int(rng.uniform(-1, 1) * hue_jitter_deg * 256 / 360)) % 256
        tex = cv2.cvtColor(hsv.astype(np.uint8), cv2.COLOR_HSV2RGB_FULL)
    if noise_std > 0:
        tex = np.clip(tex + rng.normal(0.0, noise_std, tex.shape), 0, 255).astype(np.uint8)
    return np.ascontiguousarray(tex)
