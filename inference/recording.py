"""What one episode looked like: a rerun ``.rrd`` (camera image, masks, the selected target, the grasp
rectangle, the 3-D arm with planned and executed TCP paths, joint curves, events) and a PNG strip of the
camera view at each attempt (masks, chosen target, grasp drawn). ``EpisodeRecorder(None)`` records nothing."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from .kinematics import UR5

PALETTE = np.array(
    [
        [230, 25, 75],
        [60, 180, 75],
        [255, 225, 25],
        [0, 130, 200],
        [245, 130, 48],
        [145, 30, 180],
        [70, 240, 240],
        [240, 50, 230],
        [210, 245, 60],
        [250, 190, 212],
        [0, 128, 128],
    ],
    np.uint8,
)


def overlay(p, target, scale: float = 0.5) -> np.ndarray:
    """The camera view with every mask tinted, the target outlined and its grasp rectangle drawn."""
    from .grasp_pose import grasp_rectangle

    img = p.frame.rgb.copy()
    for k, inst in enumerate(p.instances):
        c = PALETTE[k % len(PALETTE)]
        img[inst.mask] = (0.55 * img[inst.mask] + 0.45 * c).astype(np.uint8)
    if target is not None and target.instance is not None:
        cnts, _ = cv2.findContours(
            target.instance.mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE
        )
        cv2.drawContours(img, cnts, -1, (255, 255, 255), 2)
    if target is not None:
        rect = np.round(grasp_rectangle(target.grasp2d)).astype(np.int32)
        cv2.polylines(img, [rect[:4]], True, (255, 0, 0), 2)
        cv2.circle(img, tuple(int(v) for v in np.round(target.grasp2d.center_px)), 3, (255, 0, 0), -1)
        name = target.instance.class_name if target.instance is not None else "scene"
        cv2.putText(img, name, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.7, (255, 255, 255), 2)
    return cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA) if scale != 1 else img


class EpisodeRecorder:
    """Logs one episode to ``path`` (a .rrd) and keeps the per-attempt overlays for ``strip_path``."""

    def __init__(
        self,
        path: str | Path | None,
        clock=None,
        T_world_base=None,
        kinematics: UR5 | None = None,
        strip_path: str | Path | None = None,
        joint_rate_hz: float = 10.0,
    ):
        self.path = str(path) if path else None
        self.clock = clock or (lambda: 0.0)
        self.T = np.eye(4) if T_world_base is None else np.asarray(T_world_base, float)
        self.kin = kinematics or UR5()
        self.strip_path = Path(strip_path) if strip_path else None
        self.strip: list[np.ndarray] = []
        self.rate = float(joint_rate_hz)
        self.events: list[str] = []
        self.rec = None
        if self.path:
            import rerun as rr

            self.rr = rr
            Path(self.path).parent.mkdir(parents=True, exist_ok=True)
            self.rec = rr.RecordingStream("pharmagrasp", recording_id=Path(self.path).stem)
            self.rec.save(self.path)
            self.rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    def _now(self) -> None:
        self.rec.set_time("sim_time", duration=float(self.clock()))

    def _world(self, p_base: np.ndarray) -> np.ndarray:
        return p_base @ self.T[:3, :3].T + self.T[:3, 3]

    def event(self, text: str) -> None:
        self.events.append(text)
        if self.rec is not None:
            self._now()
            self.rec.log("events", self.rr.TextLog(text))

    def perception(self, p, target) -> None:
        if self.strip_path is not None:
            self.strip.append(overlay(p, target))
        if self.rec is None:
            return
        rr = self.rr
        self._now()
        self.rec.log("camera/rgb", rr.Image(p.frame.rgb))
        seg = np.zeros(p.frame.rgb.shape[:2], np.uint16)
        for k, inst in enumerate(p.instances, start=1):
            seg[inst.mask] = k
        self.rec.log("camera/masks", rr.SegmentationImage(seg))
        if target is not None:
            from .grasp_pose import grasp_rectangle

            if target.instance is not None:
                ys, xs = np.nonzero(target.instance.mask)
                self.rec.log(
                    "camera/target",
                    rr.Boxes2D(
                        array=[[xs.min(), ys.min(), xs.max() + 1, ys.max() + 1]],
                        array_format=rr.Box2DFormat.XYXY,
                        labels=[target.instance.class_name],
                    ),
                )
            self.rec.log(
                "camera/grasp", rr.LineStrips2D([grasp_rectangle(target.grasp2d)], colors=[[255, 0, 0]])
            )
            if target.grasp3d is not None:
                self.rec.log(
                    "world/grasp",
                    rr.Points3D([target.grasp3d.position_world], radii=0.006, colors=[[255, 0, 0]]),
                )

    def _arm(self, q) -> None:
        F = self.kin.frames(np.asarray(q, float))[:, :3, 3]
        self.rec.log(
            "world/arm", self.rr.LineStrips3D([self._world(F)], radii=0.01, colors=[[180, 180, 190]])
        )

    def plan(self, plan) -> None:
        if self.rec is None:
            return
        self._now()
        for name, traj in (
            ("approach", plan.approach),
            ("transfer", plan.transfer),
            ("retreat", plan.retreat),
        ):
            t = np.linspace(0, traj.duration, 60)
            q = traj.sample(t)[0]
            tcp = self.kin.forward(q)[:, :3, 3]
            self.rec.log(
                f"world/planned/{name}", self.rr.LineStrips3D([self._world(tcp)], colors=[[60, 160, 255]])
            )

    def motion(self, name: str, traj, res) -> None:
        if self.rec is None:
            return
        t_end = float(self.clock())
        t0 = t_end - float(getattr(res, "sim_time_s", traj.duration) or traj.duration)
        ts = np.arange(0.0, traj.duration, 1.0 / self.rate)
        q = traj.sample(ts)[0] if len(ts) else np.zeros((0, 6))
        for t, qi in zip(ts, q):
            self.rec.set_time("sim_time", duration=t0 + float(t))
            self.rec.log("joints/planned", self.rr.Scalars(qi))
        samples = getattr(res, "samples", None) or {}
        qx = samples.get("q")
        if qx is not None and len(qx):
            qx = np.asarray(qx, float)
            # the robot logs absolute (sim clock) times; relative ones start at the motion's start
            tx = np.asarray(samples.get("t", np.linspace(0, traj.duration, len(qx))), float)
            tx = tx - t0 if len(tx) and tx[0] >= t0 - 1e-6 else tx
            step = max(1, int(len(qx) / max(1, traj.duration * self.rate)))
            for t, qi in zip(tx[::step], qx[::step]):
                self.rec.set_time("sim_time", duration=t0 + float(t))
                self.rec.log("joints/executed", self.rr.Scalars(qi))
            tcp = self.kin.forward(qx[::step])[:, :3, 3]
            self.rec.log(
                f"world/executed/{name}", self.rr.LineStrips3D([self._world(tcp)], colors=[[255, 160, 40]])
            )
        self.rec.set_time("sim_time", duration=t_end)
        self._arm(traj.sample(np.array([traj.duration]))[0][0])
        if not res.ok:
            self.rec.log("events", self.rr.TextLog(f"{name} stopped: {res.reason}", level="WARN"))

    def close(self) -> None:
        if self.strip_path is not None and self.strip:
            h, w = max(s.shape[0] for s in self.strip), max(s.shape[1] for s in self.strip)
            tiles = [
                np.pad(s, ((0, h - s.shape[0] + 4), (0, w - s.shape[1] + 4), (0, 0))) for s in self.strip
            ]
            tiles += [np.zeros_like(tiles[0])] * (-len(tiles) % 5 if len(tiles) > 5 else 0)
            rows = [np.concatenate(tiles[i : i + 5], axis=1) for i in range(0, len(tiles), 5)]
            self.strip_path.parent.mkdir(parents=True, exist_ok=True)
            cv2.imwrite(str(self.strip_path), cv2.cvtColor(np.concatenate(rows, axis=0), cv2.COLOR_RGB2BGR))
        if self.rec is not None:
            self.rec.flush()
            self.rec = None
