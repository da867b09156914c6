"""Cornell-format grasp data a user brings: ``pcdXXXXr.png`` (RGB) + ``pcdXXXXcpos.txt`` (positive rectangles).

``cpos`` files hold groups of 4 lines ``x y``, the corners of one rectangle (REFERENCE.md "The Cornell rectangle
metric"). As in the Cornell/GG-CNN tooling, corner 0 -> 1 runs along the gripper opening (our ``width`` and the
jaw-closing angle) and corner 1 -> 2 along the jaw (our ``jaw``). A rectangle with a NaN coordinate, an unparsable
line, a huge, degenerate or outside-the-image corner, or a file whose line count is not a multiple of 4 (its
incomplete last group) is skipped with a ``CornellWarning`` naming the file and line; the rest of the file is used.
A binary or non-UTF-8 file, or an image that is not 8-bit RGB, is a ``DataError``; ``load_split`` reports such
items (``SplitSummary.bad``) and keeps the others. All rectangles are ``symmetric``.

``CornellDataModule`` feeds them to the grasp networks like the synthetic targets: one sample per image, a
``size`` x ``size`` crop centred on the mean of its rectangle centres (nothing is masked: Cornell has one object
on a plain table), split 7:2:1 by a seeded permutation when the folder has no ``splits/``.
"""

from __future__ import annotations

import math
import re
import warnings
from pathlib import Path

import numpy as np

from datasets.errors import ConfigError, DataError
from datasets.grasp_data import GraspDataModule, SplitSummary, TargetRecord, read_rgb
from datasets.grasp_maps import GraspLabel
from datasets.splits import make_splits

CPOS = re.compile(r"^pcd(\d+)cpos\.txt$")


class CornellWarning(UserWarning):
    """A Cornell rectangle was skipped; the message names the file and the line."""


def rectangle_to_label(corners: np.ndarray) -> GraspLabel:
    """(4, 2) corners (x, y) -> GraspLabel (0 -> 1 = the opening, 1 -> 2 = the jaw)."""
    d = corners[1] - corners[0]
    c = corners.mean(0)
    return GraspLabel(float(c[0]), float(c[1]), math.atan2(d[1], d[0]) % math.pi, float(np.hypot(*d)),
                      float(np.hypot(*(corners[2] - corners[1]))), "symmetric")  # fmt: skip


CORNELL_HW = (480, 640)  # the Cornell frame (H, W): the bound on coordinates when the image size is not given
MIN_SIDE_PX = 1.0  # a rectangle with an opening or jaw under this is degenerate


def _rectangle_problem(g: GraspLabel, corners: np.ndarray, hw: tuple[int, int]) -> str | None:
    """Why a parsed rectangle cannot be a grasp of an ``hw`` image (None when it can)."""
    h, w = hw
    if not all(math.isfinite(v) for v in (g.cx, g.cy, g.angle, g.width, g.jaw)):
        return "its size overflows (huge coordinates)"
    if not (0 <= g.cx < w and 0 <= g.cy < h):
        return f"its centre ({g.cx:.1f}, {g.cy:.1f}) is outside the {w}x{h} image"
    if (corners[:, 0] < -w / 2).any() or (corners[:, 0] > 1.5 * w).any() or (corners[:, 1] < -h / 2).any() or (
        corners[:, 1] > 1.5 * h
    ).any():
        return f"a corner lies far outside the {w}x{h} image"
    if g.width < MIN_SIDE_PX or g.jaw < MIN_SIDE_PX:
        return f"degenerate (opening {g.width:.2f} px, jaw {g.jaw:.2f} px)"
    return None


def read_cpos(path: str | Path, image_hw: tuple[int, int] | None = None) -> list[GraspLabel]:
    """The positive rectangles of one ``pcdXXXXcpos.txt`` (bad ones skipped with a CornellWarning).

    A file that cannot be read or is not UTF-8 text is a DataError naming it; a rectangle with a non-finite,
    unparsable, huge, degenerate or outside-the-image (``image_hw``, default the Cornell 480x640 frame)
    coordinate is skipped with a warning naming the file and line, and a file with no rectangle warns."""
    path = Path(path)
    hw = tuple(image_hw) if image_hw is not None else CORNELL_HW
    try:
        lines = path.read_text(encoding="utf-8-sig").splitlines()
    except UnicodeDecodeError as err:
        raise DataError(f"{path}: not a UTF-8 text rectangle file ({err.reason} at byte {err.start}); a cpos file "
                        "is lines of 'x y'") from None  # fmt: skip
    except OSError as err:
        raise DataError(f"{path}: cannot read ({err})") from err
    if any("\x00" in ln for ln in lines):
        raise DataError(f"{path}: binary content (NUL bytes); a cpos file is lines of 'x y'")
    numbered = [(i + 1, ln.strip()) for i, ln in enumerate(lines) if ln.strip()]
    out = []
    n_full = len(numbered) // 4 * 4
    if n_full != len(numbered):
        warnings.warn(
            f"{path}: {len(numbered)} lines is not a multiple of 4; the incomplete rectangle from line "
            f"{numbered[n_full][0]} was skipped", CornellWarning, stacklevel=2,
        )  # fmt: skip
    for k in range(0, n_full, 4):
        group = numbered[k : k + 4]
        try:
            pts = np.array([[float(v) for v in ln.split()[:2]] for _, ln in group])
            if pts.shape != (4, 2):
                raise ValueError("fewer than 2 numbers on a line")
        except ValueError as err:
            warnings.warn(f"{path}: line {group[0][0]}: unparsable rectangle ({err}); skipped", CornellWarning, stacklevel=2)
            continue
        if not np.isfinite(pts).all():
            bad = next(n for (n, _), p in zip(group, pts) if not np.isfinite(p).all())
            warnings.warn(f"{path}: line {bad}: NaN coordinate; rectangle of lines {group[0][0]}-{group[-1][0]} "
                          "skipped", CornellWarning, stacklevel=2)  # fmt: skip
            continue
        with np.errstate(over="ignore", invalid="ignore"):
            g = rectangle_to_label(pts)
        why = _rectangle_problem(g, pts, hw)
        if why:
            warnings.warn(f"{path}: lines {group[0][0]}-{group[-1][0]}: rectangle skipped, {why}", CornellWarning,
                          stacklevel=2)  # fmt: skip
            continue
        out.append(g)
    if not out:
        warnings.warn(f"{path}: no usable rectangle in the file; the image has no positive grasp", CornellWarning,
                      stacklevel=2)  # fmt: skip
    return out


def find_cornell(root: str | Path) -> list[tuple[str, Path, Path]]:
    """(id, rgb png, cpos txt) of every ``pcdXXXXcpos.txt`` under ``root`` that has its ``pcdXXXXr.png``."""
    root = Path(root)
    if not root.is_dir():
        raise DataError(f"data.root={root}: no such folder; point it at the Cornell folder (pcdXXXXr.png + cpos.txt)")
    out = []
    for cpos in sorted(root.rglob("pcd*cpos.txt")):
        m = CPOS.match(cpos.name)
        png = cpos.with_name(f"pcd{m.group(1)}r.png") if m else None
        if png is not None and png.is_file():
            out.append((m.group(1), png, cpos))
    if not out:
        raise DataError(f"{root}: no pcdXXXXcpos.txt with its pcdXXXXr.png found")
    return out


class CornellDataModule(GraspDataModule):
    """``GraspDataModule`` over a Cornell folder (``form=crop``; depth is not read)."""

    def __init__(self, root: str, split_seed: int = 0, **kw):
        if kw.get("depth"):
            raise ConfigError("data.depth=true: the Cornell reader reads RGB only (pcdXXXXr.png)")
        if int(kw.get("context_px") or 0):
            raise ConfigError("data.context_px>0: Cornell images have no target mask; use data.context_px=0")
        kw["form"] = "crop"
        super().__init__(root, **kw)
        self.split_seed = int(split_seed)
        self._files: dict[str, list] | None = None

    def load_split(self, split: str) -> tuple[list, SplitSummary]:
        if self._files is None:
            files = find_cornell(self.root)
            ids = make_splits([f[0] for f in files], seed=self.split_seed)
            by_id = {f[0]: f for f in files}
            self._files = {s: [by_id[i] for i in v] for s, v in ids.items()}
        summ, items = SplitSummary(split), []
        for _, png, cpos in self._files[split][: self._limit(split) or None]:
            summ.scenes += 1
            summ.targets += 1
            try:
                rgb = read_rgb(png)
                h, w = rgb.shape[:2]
                labels = read_cpos(cpos, (h, w))
            except DataError as err:
                summ.bad.append(str(err))
                continue
            except Exception as err:  # noqa: BLE001 - a reader bug must not stop the other items either
                summ.bad.append(f"{cpos}: unexpected {type(err).__name__} while reading it ({str(err)[:160]}); "
                                "please report")  # fmt: skip
                continue
            if not labels:
                summ.no_positive_targets += 1
                summ.no_positive_scenes += 1
                continue
            c = np.mean([[g.cx, g.cy] for g in labels], 0)
            items.append(TargetRecord(scene_dir=png.parent, group_id=0, cls="cornell", positives=labels,
                                      n_grasps=len(labels), center=(int(round(c[0])), int(round(c[1]))),
                                      origin=(0, 0), patch=rgb, patch_mask=np.ones((h, w), bool)))  # fmt: skip
        summ.kept = len(items)
        return items, summ
