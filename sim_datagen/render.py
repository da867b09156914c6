"""One offscreen renderer reused for every scene: a single GL context, a new ``MjrContext`` only when the
model changes. It renders RGB, segmentation + depth in one pass, and amodal masks (each drug alone).

Amodal masks: drugs are hidden by moving their geoms to a geom group the scene option does not draw, so
the model is never recompiled. Drugs whose image footprints cannot overlap are rendered together in one
pass (their segmentation masks do not interact), which cuts the number of passes in sparse scenes.
"""

from __future__ import annotations

import os

import numpy as np

from sim_datagen import gl  # noqa: F401
from sim_datagen.cell import MJ_TO_CV

import mujoco  # noqa: E402  isort: skip
from mujoco.rendering.classic import gl_context  # noqa: E402  isort: skip

HIDDEN_GROUP = 5


class SceneRenderer:
    """Offscreen renderer for a sequence of cell models of the same shape (one camera, cube textures).

    Two MuJoCo render contexts share one GL context: a multisampled one for RGB and a single-sample one
    for segmentation/depth (3x cheaper on a CPU rasteriser; ids need no anti-aliasing). The contexts are
    built once from ``template`` (a cell with the most drugs, so the most textures, and the same visual
    settings: render contexts keep the model's shadow/fog/clip settings); for a new model only its
    textures are uploaded.
    """

    def __init__(self, template: mujoco.MjModel, width: int = 640, height: int = 480, offsamples: int = 4):
        self.width, self.height = width, height
        self.offsamples = offsamples
        if "glfw" in getattr(gl_context.GLContext, "__module__", "") and not os.environ.get("DISPLAY"):
            raise RuntimeError(
                "mujoco was imported before MUJOCO_GL=egl was set, so it chose GLFW, which needs a display: "
                "import sim_datagen before mujoco, or export MUJOCO_GL=egl"
            )
        self._gl = gl_context.GLContext(width, height)
        self._gl.make_current()
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self.model: mujoco.MjModel | None = None
        self._ctx_rgb = self._ctx_seg = None
        self._capacity = 0
        self._make_contexts(template)
        self._scene = None
        self._cam = mujoco.MjvCamera()
        self._opt = mujoco.MjvOption()
        self._opt.geomgroup[HIDDEN_GROUP] = 0
        self._rgb = np.empty((height, width, 3), np.uint8)
        self._depth = np.empty((height, width), np.float32)

    def _make_contexts(self, model: mujoco.MjModel) -> None:
        self._free_contexts()
        saved = model.vis.quality.offsamples
        try:
            model.vis.quality.offsamples = self.offsamples
            self._ctx_rgb = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
            model.vis.quality.offsamples = 0
            self._ctx_seg = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        finally:
            model.vis.quality.offsamples = saved
        for ctx in (self._ctx_rgb, self._ctx_seg):
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, ctx)
            ctx.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR  # reversed Z: see _linear_depth
        self._capacity = model.ntex

    def _free_contexts(self) -> None:
        for ctx in (self._ctx_rgb, self._ctx_seg):
            if ctx is not None:
                ctx.free()
        self._ctx_rgb = self._ctx_seg = None

    def set_model(self, model: mujoco.MjModel, camera: str = "top") -> None:
        """Render ``model`` from now on (uploads its textures; rebuilds the contexts only if they are too small)."""
        if model.vis.global_.offwidth < self.width or model.vis.global_.offheight < self.height:
            raise ValueError("model offscreen buffer is smaller than the renderer")
        self._gl.make_current()
        if model.ntex > self._capacity:
            self._make_contexts(model)
        else:
            for i in range(model.ntex):
                mujoco.mjr_uploadTexture(model, self._ctx_rgb, i)
        self.model = model
        self._scene = mujoco.MjvScene(model, maxgeom=100 + 4 * model.ngeom)
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._cam.fixedcamid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)

    def _update(self, data: mujoco.MjData) -> None:
        mujoco.mjv_updateScene(
            self.model, data, self._opt, None, self._cam, mujoco.mjtCatBit.mjCAT_ALL, self._scene
        )

    def rgb(self, data: mujoco.MjData) -> np.ndarray:
        """(H, W, 3) uint8 RGB."""
        self._gl.make_current()
        self._update(data)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._ctx_rgb)
        mujoco.mjr_render(self._rect, self._scene, self._ctx_rgb)
        mujoco.mjr_readPixels(self._rgb, None, self._rect, self._ctx_rgb)
        return np.flipud(self._rgb).copy()

    def _segment_pass(self, data: mujoco.MjData, want_depth: bool) -> tuple[np.ndarray, np.ndarray | None]:
        self._update(data)
        flags = self._scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = 1
        flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = 1
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        try:
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._ctx_seg)
            mujoco.mjr_render(self._rect, self._scene, self._ctx_seg)
            mujoco.mjr_readPixels(self._rgb, self._depth if want_depth else None, self._rect, self._ctx_seg)
        finally:
            flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = 0
            flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = 0
            flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 1
        rgb = self._rgb.astype(np.int32)
        # colour-coded segment id: 0 = background, else the scene geom index + 1
        segid = rgb[..., 0] + (rgb[..., 1] << 8) + (rgb[..., 2] << 16)
        lut = np.full(self._scene.ngeom + 1, -1, np.int32)
        for i in range(self._scene.ngeom):
            g = self._scene.geoms[i]
            if g.objtype == mujoco.mjtObj.mjOBJ_GEOM and g.segid >= 0:
                lut[g.segid + 1] = g.objid
        geom_ids = np.flipud(lut[np.clip(segid, 0, self._scene.ngeom)])
        depth = None
        if want_depth:
            depth = np.flipud(self._linear_depth(self._depth))
        return np.ascontiguousarray(geom_ids), depth

    def _linear_depth(self, zbuf: np.ndarray) -> np.ndarray:
        """Window depth (reversed Z, as MuJoCo's offscreen buffer) to metric depth along the optical axis."""
        extent = self.model.stat.extent
        near = np.float32(self.model.vis.map.znear * extent)
        far = np.float32(self.model.vis.map.zfar * extent)
        c = -(far + near) / (far - near)
        d = -(np.float32(2) * far * near) / (far - near)
        c = np.float32(-0.5) * c - np.float32(0.5)
        d = np.float32(-0.5) * d
        return (d / (zbuf.astype(np.float64) + c)).astype(np.float32)

    def segment_depth(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """(H, W) int32 geom id per pixel (-1 = nothing) and (H, W) float32 metric depth, in one pass."""
        self._gl.make_current()
        return self._segment_pass(data, True)

    def amodal_masks(
        self,
        data: mujoco.MjData,
        geom_ids: list[int],
        footprints: list[tuple[int, int, int, int]] | None = None,
    ) -> list[np.ndarray]:
        """Full (unoccluded) mask of each geom in ``geom_ids``, as if it were alone in the cell.

        ``footprints``: conservative image boxes (x0, y0, x1, y1) per geom; geoms whose boxes do not overlap
        share one pass. Without them every geom gets its own pass.
        """
        self._gl.make_current()
        model = self.model
        saved = model.geom_group.copy()
        passes = (
            _disjoint_passes(footprints) if footprints is not None else [[i] for i in range(len(geom_ids))]
        )
        masks: list[np.ndarray | None] = [None] * len(geom_ids)
        try:
            model.geom_group[:] = HIDDEN_GROUP
            for members in passes:
                for i in members:
                    model.geom_group[geom_ids[i]] = 0
                seg, _ = self._segment_pass(data, False)
                for i in members:
                    masks[i] = seg == geom_ids[i]
                    model.geom_group[geom_ids[i]] = HIDDEN_GROUP
        finally:
            model.geom_group[:] = saved
        return masks

    def close(self) -> None:
        if self._gl is not None:
            self._gl.make_current()
            self._free_contexts()
            self._gl.free()
        self._gl = None


def _disjoint_passes(boxes: list[tuple[int, int, int, int]]) -> list[list[int]]:
    """Greedy grouping of boxes into passes whose members pairwise do not overlap."""
    passes: list[list[int]] = []
    for i, b in enumerate(boxes):
        for members in passes:
            if all(not _overlap(b, boxes[j]) for j in members):
                members.append(i)
                break
        else:
            passes.append([i])
    return passes


def _overlap(a, b) -> bool:
    return a[0] <= b[2] and b[0] <= a[2] and a[1] <= b[3] and b[1] <= a[3]


def project(points_world: np.ndarray, K: np.ndarray, T_world_cam: np.ndarray) -> np.ndarray:
    """(N, 3) world points -> (N, 3) [u, v, z_cam]."""
    R, t = T_world_cam[:3, :3], T_world_cam[:3, 3]
    pc = (points_world - t) @ R  # world -> camera (R^T (p - t))
    uv = pc @ K.T
    return np.column_stack([uv[:, 0] / pc[:, 2], uv[:, 1] / pc[:, 2], pc[:, 2]])


__all__ = ["SceneRenderer", "project", "MJ_TO_CV", "HIDDEN_GROUP"]
