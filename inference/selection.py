"""Grasp selection by mask completeness (paper, Method, "Multi-Stage Grasping Network Framework" ->
"Grasping selection"): every segmented drug gets a grasp score X from "visibility, edge clarity, and overlap
with neighboring objects"; the highest score is grasped first. The paper gives no formula, so this is ours:

    X = w_vis · V + w_edge · E − w_overlap · O + w_height · H          (weights: ``conf/pipeline/*.yaml``)

- V, visibility: the mask's area against the area the class's known dimensions (``conf/sim/catalog.yaml``)
  predict at the measured depth, ``A_mask / (a · b · (f / z)²)``, clipped to [0, 1]. The face (a, b) seen
  from above is the smallest catalog face that still contains the mask's rotated bounding rectangle and
  whose thickness fits under the measured top height (a 20 mm box standing 95 mm tall cannot show its 20 mm
  face at 20 mm above the tray); a cylinder offers its cap disc and its side rectangle.
- E, edge clarity: the mean image gradient magnitude (OpenCV Sobel of the grey image) on the mask's boundary,
  over ``edge_ref`` and clipped to 1: a drug on top has a crisp outline all round.
- O, overlap: the share of a ring just outside the mask that lies on a neighbouring mask which is *higher*
  (nearer the camera by more than ``overlap_depth_tol_m``): a neighbour lying on the drug. Contact pixels with
  no valid depth count half.
- H, height: the top of the drug above the tray floor (the mask's median depth back-projected through
  ``T_world_cam``, floor at world z = ``floor_z_m``), over ``height_ref_m`` and clipped to 1.

Pure numpy + OpenCV; used by ``inference.pipeline`` on learned or oracle masks.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np

from datasets.errors import ConfigError
from sim_datagen.catalog import DrugSpec


@dataclass
class Instance:
    """One segmented drug in the full frame (what selection and grasp detection consume)."""

    mask: np.ndarray  # (H, W) bool, visible pixels
    class_name: str
    score: float = 1.0  # detector confidence (1 for the oracle)
    group_id: int | None = None  # the simulator's instance id when known (oracle; for logging)
    completeness: float | None = None  # the simulator's ground truth (oracle only)
    on_top: bool | None = None  # the simulator's ground truth (oracle only)
    grasps: list = field(default_factory=list)  # oracle grasp candidates (meta.json format)


@dataclass
class SelectionWeights:
    """The grasp-score weights and normalisers (``pipeline.selection`` in config)."""

    # chosen on 200 val scenes of data/synth/v2 (scripts/bench_selection.py --split val --grid); the paper
    # gives no values. Edge clarity at 0.25 scores as well as 0 there (rho 0.603 vs 0.608): kept, as the paper's
    w_vis: float = 1.0
    w_edge: float = 0.25
    w_overlap: float = 2.0
    w_height: float = 0.5
    edge_ref: float = 60.0  # grey-level Sobel magnitude counted as a fully clear edge
    ring_px: int = 3  # width of the ring outside the mask searched for neighbours
    overlap_depth_tol_m: float = 0.004  # a neighbour this much nearer the camera lies on the drug
    height_ref_m: float = 0.08  # a top this high above the floor scores H = 1
    floor_z_m: float = 0.0  # tray floor height in the world frame
    face_tolerance: float = 0.15  # relative slack when matching observed extents to catalog faces
    min_area_px: int = 30  # smaller masks are not candidates

    @classmethod
    def from_config(cls, cfg) -> SelectionWeights:
        cfg = dict(cfg or {})
        known = set(cls.__dataclass_fields__)
        bad = sorted(set(cfg) - known - {"method"})
        if bad:
            raise ConfigError(
                f"pipeline.selection: unknown key(s) {bad}; known: {sorted(known)} and 'method'"
            )
        return cls(**{k: v for k, v in cfg.items() if k in known})


@dataclass
class Score:
    """The grasp score of one instance and its terms (all in [0, 1] except ``total``)."""

    visibility: float
    edge: float
    overlap: float
    height: float
    total: float
    depth_m: float  # median valid depth on the mask (NaN when none)
    face_mm: tuple[float, float] | None  # the catalog face the mask was matched to

    def as_dict(self) -> dict:
        return {
            "visibility": self.visibility,
            "edge": self.edge,
            "overlap": self.overlap,
            "height": self.height,
            "total": self.total,
            "depth_m": self.depth_m,
        }


def candidate_faces(spec: DrugSpec) -> list[tuple[float, float, float, float]]:
    """(long side, short side, thickness below it, area) in metres / m² for each way the drug can face up."""
    if spec.shape == "box":
        a, b, c = sorted((s / 1000 for s in spec.size_mm), reverse=True)
        faces = [(a, b, c), (a, c, b), (b, c, a)]
        return [(x, y, t, x * y) for x, y, t in faces]
    d, h = (s / 1000 for s in spec.size_mm)
    lying = (max(d, h), min(d, h), d, d * h)
    return [(d, d, h, np.pi * d * d / 4), lying]


def _median_valid(values: np.ndarray) -> float:
    v = values[np.isfinite(values) & (values > 0)]
    return float(np.median(v)) if v.size else float("nan")


class GraspSelector:
    """Scores every instance of a frame; ``rank`` returns indices, best first."""

    def __init__(self, catalog: Sequence[DrugSpec], weights: SelectionWeights | None = None):
        self.specs = {s.short: s for s in catalog}
        self.w = weights or SelectionWeights()

    def _visibility(self, mask, spec, z, fpx, top_height) -> tuple[float, tuple | None]:
        area_px = float(mask.sum())
        if spec is None or not np.isfinite(z) or z <= 0:
            return 0.0, None
        m_per_px = z / fpx
        pts = cv2.findNonZero(mask.astype(np.uint8))
        (_, _), (rw, rh), _ = cv2.minAreaRect(pts)
        obs_long, obs_short = max(rw, rh) * m_per_px, min(rw, rh) * m_per_px
        tol = self.w.face_tolerance
        faces = candidate_faces(spec)
        fits_height = [
            f for f in faces if not np.isfinite(top_height) or f[2] <= top_height * (1 + tol) + 0.005
        ]
        pool = fits_height or faces
        containing = [f for f in pool if f[0] >= obs_long * (1 - tol) and f[1] >= obs_short * (1 - tol)]
        face = min(containing, key=lambda f: f[3]) if containing else max(pool, key=lambda f: f[3])
        expected_px = face[3] / (m_per_px * m_per_px)
        return float(min(1.0, area_px / expected_px)), (face[0] * 1000, face[1] * 1000)

    def score(
        self,
        instances: Sequence[Instance],
        rgb: np.ndarray,
        depth_m: np.ndarray,
        K: np.ndarray,
        T_world_cam: np.ndarray | None = None,
    ) -> list[Score]:
        """Scores in the order of ``instances``. rgb (H, W, 3) uint8, depth (H, W) metres with NaN/0 invalid."""
        if not instances:
            return []
        h, w = depth_m.shape
        grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY).astype(np.float32)
        grad = cv2.magnitude(
            cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3), cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3)
        )
        grad /= 4.0  # the 3x3 Sobel's gain: a unit step reads 4
        depth = np.where(np.isfinite(depth_m) & (depth_m > 0), depth_m, np.nan).astype(np.float32)
        label = np.zeros((h, w), np.int32)  # which instance owns a pixel (last one wins on overlap)
        for i, inst in enumerate(instances, start=1):
            label[inst.mask] = i
        fpx = 0.5 * (float(K[0, 0]) + float(K[1, 1]))
        kernel = np.ones((3, 3), np.uint8)
        ring_kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * self.w.ring_px + 1,) * 2)
        pad = self.w.ring_px + 2  # the ring and the boundary reach this far past the mask
        out = []
        for i, inst in enumerate(instances, start=1):
            # every per-instance operation runs on the mask's bounding box plus ``pad`` (the same numbers as on
            # the whole frame: the box holds the mask, its boundary and its ring; at the frame's edge the box
            # edge is the frame's edge)
            rows, cols = np.flatnonzero(inst.mask.any(axis=1)), np.flatnonzero(inst.mask.any(axis=0))
            if rows.size == 0:
                out.append(Score(0.0, 0.0, 1.0, 0.0, -np.inf, float("nan"), None))
                continue
            y0, y1 = max(0, rows[0] - pad), min(h, rows[-1] + pad + 1)
            x0, x1 = max(0, cols[0] - pad), min(w, cols[-1] + pad + 1)
            box = (slice(y0, y1), slice(x0, x1))
            mask, depth_box = inst.mask[box], depth[box]
            m = mask.astype(np.uint8)
            if m.sum() < self.w.min_area_px:
                out.append(Score(0.0, 0.0, 1.0, 0.0, -np.inf, float("nan"), None))
                continue
            ys, xs = np.nonzero(m)
            z = _median_valid(depth_box[ys, xs])
            ys, xs = ys + y0, xs + x0
            top_height = float("nan")
            if np.isfinite(z) and T_world_cam is not None:
                u, v = float(np.median(xs)), float(np.median(ys))
                ray = np.array([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], 1.0]) * z
                top_height = float(
                    (np.asarray(T_world_cam)[:3, :3] @ ray + np.asarray(T_world_cam)[:3, 3])[2]
                )
                top_height -= self.w.floor_z_m
            vis, face = self._visibility(mask, self.specs.get(inst.class_name), z, fpx, top_height)
            boundary = (m - cv2.erode(m, kernel)).astype(bool)
            edge = (
                float(np.clip(grad[box][boundary] / self.w.edge_ref, 0.0, 1.0).mean()) if boundary.any() else 0.0
            )
            ring = cv2.dilate(m, ring_kernel).astype(bool) & ~mask
            n_ring = int(ring.sum())
            overlap = 0.0
            if n_ring:
                lab = label[box]
                contact = ring & (lab > 0) & (lab != i)
                dz = depth_box[contact]
                known = np.isfinite(dz)
                higher = int((dz[known] < z - self.w.overlap_depth_tol_m).sum()) if np.isfinite(z) else 0
                overlap = (higher + 0.5 * int((~known).sum())) / n_ring
            height = (
                float(np.clip(top_height / self.w.height_ref_m, 0.0, 1.0)) if np.isfinite(top_height) else 0.0
            )
            total = (
                self.w.w_vis * vis
                + self.w.w_edge * edge
                - self.w.w_overlap * overlap
                + self.w.w_height * height
            )
            out.append(Score(vis, edge, float(overlap), height, float(total), z, face))
        return out

    def rank(self, scores: Sequence[Score]) -> list[int]:
        """Instance indices by descending total score (ties: the earlier instance first)."""
        return sorted(range(len(scores)), key=lambda k: (-scores[k].total, k))


def oracle_rank(instances: Sequence[Instance]) -> list[int]:
    """The simulator's order: on-top drugs first, then by ground-truth completeness (perception=oracle)."""
    return sorted(
        range(len(instances)),
        key=lambda k: (not bool(instances[k].on_top), -(instances[k].completeness or 0.0), k),
    )
