"""``Pipeline``: the paper's multi-stage pick (Method, Fig. 1): SR -> YOLO-EASB -> grasp selection -> IAFFGA-Net
-> 3-D grasp -> IK -> 3-5-3 planning -> execution, behind the ``Camera`` and ``Robot`` interfaces.

Stages (``conf/pipeline/*.yaml``), each switchable for the paper's Table 4 rows:

- ``sr.where``: ``off`` | ``frame`` (the camera's 320x240 stream super-resolved to 640x480 before segmentation,
  the paper) | ``crop`` (bicubic frame for segmentation; the target's 160x160 low-res crop super-resolved to
  the grasp net's 320x320 input). The low-res stream is the frame downscaled by the model card's scale;
- ``segmentation``: ``inference.Segmenter`` over its model card; off -> grasp detection on the full scene;
- ``selection.method``: ``score`` (``inference.selection``, the mask-completeness grasp score) | ``oracle``
  (the simulator's on_top / completeness) | ``confidence`` (the detector's score);
- grasp detection: ``inference.grasp_detector.GraspDetector`` on the isolated target crop (or the letterboxed
  full scene when segmentation is off).

``perception=oracle`` replaces the learned stages with the simulator's ground truth (masks, completeness,
grasps: ``SimCell.ground_truth()``), so the execution stack is measured on its own. Models load from
ONNX + model card only; nothing here imports ``training``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np

from datasets.errors import ConfigError

from .camera import Frame
from .grasp_check import FingerCheck, order_by_finger_clearance, with_centre_slide
from .grasp_pose import (
    Grasp2D,
    Grasp3D,
    GraspPoseError,
    JawGeometry,
    finger_wall_contact,
    footprint_world,
    grasp_to_world,
    top_tilt_deg,
)
from .oracle_grasps import end_cap_grasp, recheck_footprints
from .selection import GraspSelector, Instance, Score, SelectionWeights, oracle_rank
from .top_grasp import TopFallback

PERCEPTIONS = ("oracle", "learned")
SR_PLACES = ("off", "frame", "crop")
SELECTIONS = ("auto", "score", "oracle", "confidence")


class NothingFound(RuntimeError):
    """Perception found no instance / no grasp (a model returning nothing, an empty tray)."""


@dataclass
class Perception:
    """One capture and what the stages made of it."""

    frame: Frame
    image: np.ndarray  # (H, W, 3) the full-frame image the stages saw (after frame SR when on)
    instances: list[Instance]
    scores: list[Score] | None
    ranking: list[int]  # instance indices, best first
    timings_ms: dict[str, float] = field(default_factory=dict)


@dataclass
class Target:
    """The chosen drug and its grasp."""

    index: int  # into Perception.instances (-1: full-scene grasp with segmentation off)
    instance: Instance | None
    grasp2d: Grasp2D
    grasp3d: Grasp3D | None = None
    source: str = "net"  # "net" (the grasp net, or the oracle) | "depth_top" (top_grasp) | "wall_turn" (turned)


def _pick_oracle_grasp(inst: Instance) -> Grasp2D | None:
    """The simulator's best candidate: collision-free only (the labels' finger-footprint check), uncovered
    first, then nearest the mask centre. None when the drug offers no collision-free grasp (e.g. a lying
    cylinder against the tray wall: its jaws must close across it, so one finger would hit the wall)."""
    free = [g for g in inst.grasps if g.get("collision_free", True)]
    if not free:
        return None
    ys, xs = np.nonzero(inst.mask)
    c = np.array([xs.mean(), ys.mean()]) if xs.size else np.zeros(2)

    def key(g):
        d = float(np.hypot(*(np.asarray(g["center_px"]) - c)))
        return (g.get("mode") == "end_cap", not g.get("on_top", True), d)

    return Grasp2D.from_meta(min(free, key=key))


def _card(models_dir: Path, name: str | None) -> Path | None:
    if not name:
        return None
    p = Path(name)
    p = p if p.is_absolute() or p.exists() else models_dir / p
    return p if p.suffix == ".json" else p.with_suffix(".json")


class Pipeline:
    """Perception and motion of one pick; the episode loop (``inference.episode``) drives it."""

    def __init__(
        self,
        cfg,
        camera,
        robot,
        motion,
        catalog,
        ground_truth: Callable[[], list[dict]] | None = None,
        faults=None,
    ):
        self.cfg = cfg
        self.camera, self.robot, self.motion = camera, robot, motion
        self.perception = str(cfg.get("perception", "oracle"))
        if self.perception not in PERCEPTIONS:
            raise ConfigError(f"perception: {self.perception!r} is not one of {PERCEPTIONS}")
        stages = cfg.get("stages") or {}
        where = (stages.get("sr") or {}).get("where", "off")
        self.sr_where = (
            "off" if where is False or where is None else str(where)
        )  # YAML reads a bare off as False
        if self.sr_where not in SR_PLACES:
            raise ConfigError(f"pipeline.stages.sr.where: {self.sr_where!r} is not one of {SR_PLACES}")
        self.use_segmentation = bool(stages.get("segmentation", True))
        sel = dict(cfg.get("selection") or {})
        self.selection = str(sel.get("method", "score"))
        if self.selection not in SELECTIONS:
            raise ConfigError(f"pipeline.selection.method: {self.selection!r} is not one of {SELECTIONS}")
        if self.selection == "auto":
            self.selection = "oracle" if self.perception == "oracle" else "score"
        self.selector = GraspSelector(catalog, SelectionWeights.from_config(sel))
        g = dict(cfg.get("grasp") or {})
        self.margin_m = float(g.get("margin_m", 0.01))
        self.stroke_m = float(g.get("stroke_m", 0.085))
        self.top_k = int(g.get("top_k", 3))
        self.finger_check = FingerCheck.from_config(g.get("depth_check"))
        self.end_cap_grasps = bool(g.get("oracle_end_caps", True))
        self.recheck_footprints = bool(g.get("oracle_recheck_footprints", True))
        self.tray_size_m = g.get("tray_size_m")  # inner floor (world frame, centred at the origin); None = no check
        self.wall_clearance_m = float(g.get("wall_clearance_m", 0.004))
        self.defer_tilt_deg = float(g.get("defer_tilt_deg", 0.0))
        self.centre_slide = bool(g.get("centre_slide", False))
        self.equator_tolerance_m = float(g.get("equator_tolerance_m", 0.003))
        self.min_insertion_m = float(g.get("min_insertion_m", 0.0))
        self.jaw = JawGeometry(top_continuation_m=float(g.get("top_continuation_m", 0.0)))
        self.top_fallback = TopFallback.from_config(g)
        self.wall_turn = bool(g.get("wall_turn", False))
        self.finger_m = (float(g.get("pad_width_m", 0.02)), float(g.get("finger_thickness_m", 0.01)))
        self.jaw_class_check = bool(g.get("jaw_class_check", False)) and self.perception != "oracle"
        self.jaw_pad_press_m = float(g.get("jaw_pad_press_m", 0.0007))
        self.jaw_class_tolerance_m = float(g.get("jaw_class_tolerance_m", 0.0015))
        self.jaw_class_shapes = tuple(g.get("jaw_class_shapes", ("cylinder",)))
        self.ground_truth = ground_truth
        self.faults = faults
        self.segmenter = self.detector = self.sr = None
        if self.perception == "oracle":
            self.sr_where = "off"  # SR only feeds the learned stages the oracle replaces
            if ground_truth is None:
                raise ConfigError("perception=oracle needs the simulator's ground truth (a SimCell)")
        else:
            self._load_models(cfg)

    # -- models -------------------------------------------------------------------------------------
    def _load_models(self, cfg) -> None:
        models = cfg.get("models") or {}
        root = Path(models.get("dir") or "models")  # build_pipeline resolves null (inference.model_dir)
        threads = int(models.get("threads", 2))
        seg_card, grasp_card = _card(root, models.get("segmenter")), _card(root, models.get("grasp"))
        sr_card = _card(root, models.get("sr"))
        missing = [
            f"{k} ({p})"
            for k, p, need in (
                ("models.segmenter", seg_card, self.use_segmentation),
                ("models.grasp", grasp_card, True),
                ("models.sr", sr_card, self.sr_where != "off"),
            )
            if need and (p is None or not p.is_file())
        ]
        if missing:
            raise ConfigError(
                f"perception=learned: model card(s) not found: {', '.join(missing)}; export them with "
                "`python -m training.export checkpoint=... out=models/`, or run with perception=oracle"
            )
        if self.use_segmentation:
            from .segmenter import Segmenter

            self.segmenter = Segmenter.from_card(seg_card, threads=threads)
        from .grasp_detector import GraspDetector

        self.detector = GraspDetector.from_card(grasp_card, threads=threads)
        if self.sr_where != "off":
            from .super_resolution import SuperResolver

            self.sr = SuperResolver(sr_card.with_suffix(".onnx"), sr_card, threads=threads)

    # -- perception ---------------------------------------------------------------------------------
    def _low_res(self, rgb: np.ndarray) -> np.ndarray:
        h, w = rgb.shape[:2]
        k = self.sr.scale
        return cv2.resize(rgb, (w // k, h // k), interpolation=cv2.INTER_AREA)

    def perceive(self, exclude: Callable[[Instance], bool] | None = None) -> Perception:
        """Capture, segment (or read the ground truth) and rank; ``exclude`` drops instances (e.g. an order's
        other classes, targets that just failed to plan). Raises NothingFound when no instance is left."""
        t = {}
        t0 = time.perf_counter()
        frame = self.camera.capture()
        frame.check()
        if self.faults is not None and self.faults.fire("depth"):
            frame.depth_m = np.full_like(frame.depth_m, np.nan)
        t["capture"] = (time.perf_counter() - t0) * 1e3
        image = frame.rgb
        if self.sr_where == "frame":
            t0 = time.perf_counter()
            image = self.sr(self._low_res(frame.rgb))
            t["sr"] = (time.perf_counter() - t0) * 1e3
        elif self.sr_where == "crop":
            lr = self._low_res(frame.rgb)
            image = cv2.resize(lr, frame.rgb.shape[1::-1], interpolation=cv2.INTER_CUBIC)
        t0 = time.perf_counter()
        instances = self._instances(image, frame)
        if self.perception == "learned":
            instances = [i for i in instances if self._in_tray(i, frame)]
        t["segmentation"] = (time.perf_counter() - t0) * 1e3
        if self.faults is not None and self.faults.fire("model_empty"):
            instances = []
        if exclude is not None:
            instances = [i for i in instances if not exclude(i)]
        if not instances and (self.use_segmentation or self.perception == "oracle"):
            raise NothingFound("perception: no drug instance found in the frame")
        t0 = time.perf_counter()
        scores = None
        if not instances:
            ranking = []
        elif self.selection == "score":
            scores = self.selector.score(instances, image, frame.depth_m, frame.K, frame.T_world_cam)
            ranking = self.selector.rank(scores)
        elif self.selection == "oracle":
            if instances[0].completeness is None:
                raise ConfigError(
                    "pipeline.selection.method=oracle needs perception=oracle (ground-truth completeness)"
                )
            ranking = oracle_rank(instances)
        else:
            ranking = sorted(range(len(instances)), key=lambda k: -instances[k].score)
        t["selection"] = (time.perf_counter() - t0) * 1e3
        return Perception(frame, image, instances, scores, ranking, t)

    def _in_tray(self, inst: Instance, frame: Frame, margin_m: float = 0.01) -> bool:
        """Is the instance's footprint centre (median of its mask pixels in the world) inside the tray? The
        dispensing box beside the tray is at the image edge: drugs already placed there are not targets."""
        if self.tray_size_m is None:
            return True
        pts = footprint_world(inst.mask, frame.depth_m, frame.K, frame.T_world_cam, step=3)
        if not len(pts):
            return True  # no valid depth: the depth checks downstream report it
        c = np.median(pts[:, :2], axis=0)
        return bool(np.all(np.abs(c) <= np.asarray(self.tray_size_m, float) / 2 + margin_m))

    def _instances(self, image: np.ndarray, frame: Frame) -> list[Instance]:
        if self.perception == "oracle":
            out = []
            for d in self.ground_truth():
                mask = np.asarray(d["mask"], bool)
                if not mask.any():
                    continue
                grasps = list(d.get("grasps") or [])
                if self.recheck_footprints:
                    grasps = [g if g.get("collision_free", True) else
                              dict(g, collision_free=recheck_footprints(g, mask, frame.depth_m, frame.K))
                              for g in grasps]
                spec = self.selector.specs.get(str(d["class"]))
                if self.end_cap_grasps and spec is not None and "pose" in d:
                    g = end_cap_grasp(spec, d["pose"], mask, frame.depth_m, frame.K, frame.T_world_cam)
                    if g is not None:
                        grasps.append(g)
                out.append(Instance(mask, str(d["class"]), 1.0, int(d["group_id"]), float(d["completeness"]),
                                    bool(d["on_top"]), grasps))
            return out
        if not self.use_segmentation:
            return []
        det = self.segmenter(image)
        return [Instance(det.masks[i], det.class_names[i], float(det.scores[i])) for i in range(len(det))]

    # -- grasp --------------------------------------------------------------------------------------
    def _grasps_on(self, p: Perception, inst: Instance | None) -> list[Grasp2D]:
        """The grasp candidates on ``inst`` (None: on the full scene), best first: the network's ``top_k``, or
        with ``grasp.depth_check`` its wider top-k with the candidates whose finger footprints are free in the
        depth image first (``inference.grasp_check``), at most ``top_k`` of them tried; with ``grasp.centre_slide``
        the best one slid along its jaws to the mask's centre goes first where its fingers are free."""
        found = self._detected(p, inst)
        chk = self.finger_check
        if chk is not None and inst is not None and found:
            found, _ = order_by_finger_clearance(found, inst.mask, p.frame.depth_m, p.frame.K, chk)
            found = found[: self.top_k]
        if self.centre_slide and inst is not None and self.perception != "oracle":  # ours
            found = with_centre_slide(found, inst.mask, p.frame.depth_m, p.frame.K)
        return found

    def _detected(self, p: Perception, inst: Instance | None) -> list[Grasp2D]:
        if self.perception == "oracle":
            g = _pick_oracle_grasp(inst)
            return [g] if g is not None else []
        depth = p.frame.depth_m
        if inst is None:
            return list(self.detector.detect_on_scene(p.image, depth=depth, top_k=self.top_k))
        chk = self.finger_check
        top_k, kw = (self.top_k, {}) if chk is None else (chk.top_k, {"decode_overrides": chk.decode_overrides})
        if self.sr_where != "crop":
            found = self.detector.detect_on_target(p.image, inst.mask, depth=depth, top_k=top_k, **kw)
            return list(found) if found else []
        from datasets.grasp_crop import isolate_target, target_problem

        if target_problem(inst.mask):
            return []
        k = self.sr.scale
        size = int(getattr(self.detector, "size", 320))  # the grasp net's input side (model card)
        lr = self._low_res(p.frame.rgb)
        m_lr = cv2.resize(inst.mask.astype(np.uint8), lr.shape[1::-1], interpolation=cv2.INTER_NEAREST) > 0
        ctx = int(getattr(self.detector, "context_px", 0))
        fill = int(getattr(self.detector, "fill", 0))
        crop = isolate_target(lr, m_lr, size=size // k, fill=fill, context_px=-(-ctx // k))
        big = self.sr(crop.image)
        big_mask = cv2.resize(crop.mask.astype(np.uint8), (size, size), interpolation=cv2.INTER_NEAREST) > 0
        big_kept = cv2.resize(crop.kept.astype(np.uint8), (size, size), interpolation=cv2.INTER_NEAREST) > 0
        big[~big_kept] = fill  # SR blurs the edge of the fill: what was fill stays fill
        out = []
        ox, oy = crop.offset_xy
        for g in self.detector.detect(big, top_k=top_k, mask=big_mask, **kw):
            u, v = g.center_px
            out.append(Grasp2D((u + ox * k, v + oy * k), g.angle_rad, g.width_px, g.score, g.jaw_size_px))
        return out

    def choose_target(
        self, p: Perception, reference_yaw: float = 0.0, avoid: Sequence[Grasp3D] = ()
    ) -> tuple[Target, dict]:
        """The best-ranked instance with a grasp that becomes a valid 3-D pose. Returns (target, timings);
        raises NothingFound when no instance offers one (reasons in the message). ``avoid``: grasps that just
        failed (the episode loop's memory); a candidate within 15 mm and 20 deg of one is not tried again."""
        t0 = time.perf_counter()
        reasons = []
        order = self._flat_first(p) if p.instances else [-1]
        t_pose = 0.0

        def posed(inst, g: Grasp2D, mask) -> Grasp3D | None:
            """The 3-D pose of candidate ``g`` (jaws centred on ``mask``), or None with the reason noted."""
            nonlocal t_pose
            t1 = time.perf_counter()
            try:
                g3 = grasp_to_world(g, p.frame.depth_m, p.frame.K, p.frame.T_world_cam, mask=mask,
                                    margin_m=self.margin_m, reference_yaw=reference_yaw, stroke_m=self.stroke_m,
                                    jaw=self.jaw)
                why = (self._near_wall(g3) or self._too_shallow(g3) or self._above_equator(inst, g, g3)
                       or _failed_before(g3, avoid))  # fmt: skip
            except GraspPoseError as err:
                why = str(err)
            finally:
                t_pose += time.perf_counter() - t1
            if why:
                reasons.append(f"{self._name(inst)}: {why}")
                return None
            return g3

        for idx in order:
            inst = p.instances[idx] if idx >= 0 else None
            grasps = self._grasps_on(p, inst)
            if not grasps:
                reasons.append(f"{self._name(inst)}: no grasp")
            n_reasons, walled = len(reasons), []
            for g in grasps:
                g3 = posed(inst, g, None if inst is None else inst.mask)
                if g3 is not None:
                    return Target(idx, inst, g, g3), self._timings(t0, t_pose)
                walled += [g] if "tray wall" in reasons[-1] else []
            if self.wall_turn and inst is not None and self.perception != "oracle":
                for g in walled:  # ours: the same centre, the jaws turned a quarter (closing along the wall)
                    turned = replace(g, angle_rad=(g.angle_rad + math.pi / 2) % math.pi)
                    g3 = posed(inst, turned, inst.mask)
                    if g3 is not None:
                        return Target(idx, inst, turned, g3, "wall_turn"), self._timings(t0, t_pose)
            # every net candidate closed along the drug's length (GraspPoseError)
            spans_only = all("along the jaw-closing line" in r for r in reasons[n_reasons:])
            found = None
            if inst is not None and self.perception != "oracle":
                found = self.top_fallback.candidate(inst.mask, p.frame, len(grasps), spans_only)
            if found is not None:  # the depth's own candidate (inference/top_grasp.py), on the grown top
                g3 = posed(inst, *found)
                if g3 is not None:
                    return Target(idx, inst, found[0], g3, "depth_top"), self._timings(t0, t_pose)
        raise NothingFound("no graspable target: " + "; ".join(reasons[:6]))

    @staticmethod
    def _timings(t0: float, t_pose: float) -> dict:
        return {"grasp": (time.perf_counter() - t0 - t_pose) * 1e3, "pose": t_pose * 1e3}

    def class_from_jaw_gap(self, class_name: str | None, gap_m: float) -> tuple[str | None, str]:
        """(class, why): the drug class the closed jaws measure. The pads close on the drug and stop at its width
        across the closing line less ``grasp.jaw_pad_press_m`` (the pads press in; measured in the cell: 0.6-0.8
        mm on the four cylinders). The perceived class stands when one of its catalog sizes explains the gap
        within ``grasp.jaw_class_tolerance_m``; otherwise, when exactly ONE other class of the same shape does,
        the target is re-named to it (the segmenter's weakest confusion, Niuhuang 25 mm seen as Vitamin E 30
        mm, is 5 mm apart at the jaws). Anything else (a neighbour between the pads, a tilted hold) leaves the
        name as perceived. Off (``grasp.jaw_class_check``) or with oracle perception: the name stands.

        Only drugs of the shapes in ``grasp.jaw_class_shapes`` (default: cylinders) are re-named. A cylinder held
        across its axis gives its diameter whatever the grasp angle; a box gives whichever faces the pads met,
        tilted or across a corner, and the box sizes of the catalog lie close together: over 50 learned episodes
        with boxes included, 3 of the 4 box re-names that the referee judged were wrong (a right name changed)."""
        if not self.jaw_class_check or class_name is None or not np.isfinite(gap_m) or gap_m <= 0:
            return class_name, ""
        specs = self.selector.specs
        spec = specs.get(class_name)
        if spec is None or spec.shape not in self.jaw_class_shapes:
            return class_name, ""
        width = gap_m + self.jaw_pad_press_m

        def miss(s) -> float:
            return min(abs(d / 1000 - width) for d in s.size_mm)

        if miss(spec) <= self.jaw_class_tolerance_m:
            return class_name, ""
        fits = [n for n, s in specs.items() if n != class_name and s.shape == spec.shape
                and miss(s) <= self.jaw_class_tolerance_m]  # fmt: skip
        if len(fits) != 1:
            return class_name, ""
        sizes = "/".join(f"{d:g}" for d in specs[fits[0]].size_mm)
        return fits[0], f"jaw gap {1000 * gap_m:.1f} mm fits {fits[0]} ({sizes} mm), not {class_name}"

    def _flat_first(self, p: Perception) -> list[int]:
        """The ranking with drugs whose top tilts more than ``grasp.defer_tilt_deg`` (leaning on a neighbour)
        moved to the end: the pads close on the edges of a tilted box and it slips out. Once its neighbours
        are gone it usually lies flat."""
        if self.defer_tilt_deg <= 0:
            return list(p.ranking)
        f = p.frame
        tilted = set()
        for k in p.ranking:
            tilt = top_tilt_deg(p.instances[k].mask, f.depth_m, f.K, f.T_world_cam)
            if tilt is not None and tilt > self.defer_tilt_deg:
                tilted.add(k)
        return [k for k in p.ranking if k not in tilted] + [k for k in p.ranking if k in tilted]

    def _above_equator(self, inst: Instance | None, g: Grasp2D, g3: Grasp3D) -> str:
        """Why the pads would close above a lying cylinder's equator ("" if they would not): where a neighbour
        keeps the finger tips shallow, closing across the diameter squeezes the cylinder down and out of the
        jaws (a slip). The class's catalog diameter sets the depth needed (``grasp.equator_tolerance_m``)."""
        spec = self.selector.specs.get(inst.class_name) if inst is not None else None
        if spec is None or spec.shape != "cylinder" or g3.width_m > spec.size_mm[0] / 1000 * 1.3:
            return ""  # not a cylinder, or not closing across its diameter (an end-cap grasp)
        diameter, length = spec.size_mm[0] / 1000, spec.size_mm[1] / 1000
        if g3.surface_world[2] > (diameter + length) / 2:
            return ""  # upright
        need = diameter / 2 - self.equator_tolerance_m
        if g3.insertion_m >= need:
            return ""
        return f"the pads would close above the equator ({1000 * g3.insertion_m:.0f} of {1000 * need:.0f} mm deep)"

    def _too_shallow(self, g3: Grasp3D) -> str:
        """Why the pads could not reach the target's sides ("" if they can): something seen under a finger's
        footprint (a taller neighbour) keeps the tips less than ``grasp.min_insertion_m`` below the target's top,
        so the jaws would close above it."""
        if g3.insertion_m >= self.min_insertion_m:
            return ""
        return (f"the finger tips would stop {1000 * g3.insertion_m:.0f} mm below the target's top (need "
                f"{1000 * self.min_insertion_m:.0f} mm): something under a finger")  # fmt: skip

    def _near_wall(self, g3: Grasp3D) -> str:
        """Why the open fingers would touch a tray wall ("" if they do not; ``grasp_pose.finger_wall_contact``)."""
        if self.tray_size_m is None:
            return ""
        return finger_wall_contact(g3, self.tray_size_m, self.wall_clearance_m, self.finger_m)

    @staticmethod
    def _name(inst: Instance | None) -> str:
        if inst is None:
            return "scene"
        return f"{inst.class_name}#{inst.group_id}" if inst.group_id is not None else inst.class_name

    # -- motion helpers -----------------------------------------------------------------------------
    def reference_yaw(self) -> float:
        """The current TCP's jaw-line angle in the world (for the half-turn choice of the next grasp)."""
        T = self.motion.T_world_base @ self.robot.state().T_base_tcp
        return float(math.atan2(T[1, 1], T[0, 1]))


def _failed_before(g3: Grasp3D, avoid: Sequence[Grasp3D], dist_m: float = 0.015, yaw_deg: float = 20.0) -> str:
    """Why ``g3`` is not tried ("" if it is new): the same grasp (position within ``dist_m``, jaw line within
    ``yaw_deg``, modulo a half turn) failed on an earlier attempt."""
    for f in avoid:
        d_yaw = abs((g3.yaw_rad - f.yaw_rad + np.pi / 2) % np.pi - np.pi / 2)
        if np.linalg.norm(g3.position_world[:2] - f.position_world[:2]) < dist_m and d_yaw < np.radians(yaw_deg):
            return "the same grasp failed on an earlier attempt"
    return ""
