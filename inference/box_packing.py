"""Where in the dispensing box the next drug goes: the cell's memory of what it has put there (not in the paper).

The paper places every drug at one point in the box. Ten drugs of Table 5 cover about 70 % of our 260 x 260 mm
box floor, so they pile up, and the next drug, hanging below the fingers as it comes in low over the pile, shoves
or levers the drugs already there over the rim (stop 33: 3 of the 8 drugs missing from the oracle's Table 5 had
been placed, then knocked out). ``BoxPacker`` keeps a height map of the box floor (``cell_m`` cells, box frame)
from the drugs the cell has released (their footprint from the catalog size and the grasp, at the commanded
release point), and answers:

- ``choose``: the release point for the next drug: the lowest support first (a bare floor before a pile), then
  upstream first (the direction a transfer arrives in, ``MotionPlanner.arrival_direction``: what lies upstream is
  flown over, not shoved; the footprint's downstream edge as far upstream as it goes, then to one side: a
  bottom-left fill), the drug turned about the TCP to line up with the walls (``align``), or a quarter more
  (``turns_deg``) where that fits it lower or further upstream;
- ``support``: how high the pile is under that footprint, so the release happens above it, not into it;
- ``local_top``: the pile top around a point, so a transfer's hanging drug is checked against the pile inside the
  box as it is against the rims outside it.

It is open-loop, as a real cell without a camera over the box would be: a drug that bounced or was shoved lies
elsewhere than recorded. ``reset`` at every episode.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

# The fixed release points in the box (``pipeline.motion.slot_order``, with ``enabled: false``; before stop 33) (world x, y in units of ``slot_pitch_m`` from its centre), by ``slot_order``; the
# tenth and later drugs go on top of the first ones.
#   corners: the corners first, so drugs do not pile up on one spot;
#   near_first: the row nearest the tray first, the far row last (written for a tray at the box's +x and
#     turned toward wherever the tray, the world origin, lies);
#   downstream_last: in the direction a transfer arrives in, upstream first. The arm swings about its base,
#     so a transfer enters the box along the tangent of that circle (here toward -x and -y), and the drug
#     hanging from the set-down shoves what lies in its way downstream: drugs released there early went over
#     the downstream rims.
PLACE_SLOT_ORDERS = {  # downstream_last: the corners' points, sorted by ``MotionPlanner.place_slots``
    "corners": np.array([(-1, -1), (1, 1), (-1, 1), (1, -1), (0, 0), (-1, 0), (1, 0), (0, -1), (0, 1)], float),
    "near_first": np.array([(1, -1), (1, 1), (1, 0), (0, -1), (0, 1), (0, 0), (-1, -1), (-1, 1), (-1, 0)], float),
}
PLACE_SLOTS = PLACE_SLOT_ORDERS["corners"]
SLOT_ORDERS = (*PLACE_SLOT_ORDERS, "downstream_last")
FILL_FROM = ("upstream", "downstream")


@dataclass
class PackingParams:
    """``pipeline.box_packing`` in config (metres)."""

    enabled: bool = True  # false: the fixed release points of ``pipeline.motion.slot_order`` (before stop 33)
    cell_m: float = 0.005  # height-map cell
    wall_margin_m: float = 0.012  # the footprint's edge at least this far from the inner walls
    gap_m: float = 0.005  # a released drug's footprint is recorded this much larger on every side
    level_m: float = 0.01  # supports within this of each other count as equally low
    # turns of the drug about the TCP tried at the release: from the turn that lines it up with the box's walls
    # (``align``; at most 45 deg either way), else from the orientation it is carried in
    align: bool = True
    turns_deg: tuple = (0.0, 90.0)
    # the release point (where the next capture happens: no retreat) at most this far from the box centre toward
    # the tray, so the arm stays off the tray floor in the camera's view (tests/test_sim_cell.py); the drug itself
    # may reach the wall
    toward_tray_m: float = 0.06
    sweep_clearance_m: float = 0.01  # a hanging drug's bottom above the pile inside the box (as rim_clearance_m)
    descent_radius_m: float = 0.05  # within this of the release point the final descent is not checked
    # which end of the box fills first along the transfers' arrival direction: upstream (the tray side: later
    # drugs are flown over the earlier ones, the final descent moves away from them) | downstream (the far side:
    # nothing is flown over, the final descent moves toward the earlier drugs)
    fill_from: str = "upstream"

    @classmethod
    def from_config(cls, cfg) -> PackingParams:
        from datasets.errors import ConfigError

        cfg = dict(cfg or {})
        bad = sorted(set(cfg) - set(cls.__dataclass_fields__))
        if bad:
            raise ConfigError(f"pipeline.box_packing: unknown key(s) {bad}; known: {sorted(cls.__dataclass_fields__)}")
        out = {}
        for k, v in cfg.items():
            if k in ("enabled", "align"):
                if not isinstance(v, bool):
                    raise ConfigError(f"pipeline.box_packing.{k}: expected true or false, got {v!r}")
                out[k] = v
            elif k == "fill_from":
                if v not in FILL_FROM:
                    raise ConfigError(f"pipeline.box_packing.fill_from: {v!r} is not one of {list(FILL_FROM)}")
                out[k] = str(v)
            elif k == "turns_deg":
                out[k] = tuple(float(t) for t in v)
                if not out[k]:
                    raise ConfigError("pipeline.box_packing.turns_deg: give at least one turn, e.g. [0]")
            else:
                out[k] = float(v)
                if out[k] < 0:
                    raise ConfigError(f"pipeline.box_packing.{k}: must be >= 0, got {v!r}")
        return cls(**out)


@dataclass
class Spot:
    """A release point: ``offset_world`` (x, y) from the box centre, the extra ``turn_rad`` of the drug about the
    TCP (world z), the ``support_m`` (pile top under the footprint, above the box floor) and the footprint's
    corners (4, 2) in the box frame, relative to the box centre."""

    offset_world: np.ndarray
    turn_rad: float
    support_m: float
    corners_box: np.ndarray


def footprint_corners(axis_world, across_m: float, along_m: float) -> np.ndarray:
    """(4, 2) world x-y corners, about the origin, of a drug ``across_m`` wide along the jaw-closing line
    ``axis_world`` (unit 2-vector) and ``along_m`` long across it."""
    a = np.asarray(axis_world, float)
    a = a / np.linalg.norm(a)
    b = np.array([-a[1], a[0]])
    h, w = 0.5 * across_m, 0.5 * along_m
    return np.array([h * a + w * b, -h * a + w * b, -h * a - w * b, h * a - w * b])


def lying_extent(shape: str, size_m, across_m: float) -> tuple[float, float, float]:
    """(across, along, height) of a drug held with ``across_m`` between the jaws (the measured jaw gap): the side
    nearest the gap is across, the longest side of the rest lies along, the remaining one stands up. A box
    gripped across its thinnest side lies on its edge; a cylinder ([diameter, height]) gripped across its length
    lies along the jaws."""
    if shape == "cylinder":
        d, h = float(size_m[0]), float(size_m[1])
        return (h, d, d) if abs(across_m - h) < abs(across_m - d) else (d, h, d)
    dims = sorted(float(x) for x in size_m)  # thinnest, middle, longest
    k = int(np.argmin([abs(across_m - x) for x in dims[:2]]))
    return dims[k], dims[2], dims[1 - k]


class BoxPacker:
    """The height map of the box floor and the release-point choice (module docstring)."""

    def __init__(self, centre_world, box_R, inner_size_m, arrival_world, params: PackingParams | None = None):
        self.p = params or PackingParams()
        self.centre = np.asarray(centre_world, float).reshape(-1)[:2]
        self.R = np.asarray(box_R, float)  # box -> world (2, 2); box frame = R.T @ (p - centre)
        self.half = np.asarray(inner_size_m, float) / 2
        self.n = np.maximum(np.round(2 * self.half / self.p.cell_m).astype(int), 1)  # (nx, ny) cells
        self.arrival_box = self.R.T @ (np.asarray(arrival_world, float) / np.linalg.norm(arrival_world))
        to_tray = -self.centre  # the tray floor's centre is the world origin
        self.to_tray_box = self.R.T @ (to_tray / max(np.linalg.norm(to_tray), 1e-9))
        if self.p.align:  # rows along the wall the transfers come over: the box axis nearest the arrival
            k = int(np.argmax(np.abs(self.arrival_box)))
            self.arrival_box = np.eye(2)[k] * np.sign(self.arrival_box[k])
        # cell centres, box frame: xs (nx,), ys (ny,)
        self.xs = (np.arange(self.n[0]) + 0.5) * (2 * self.half[0] / self.n[0]) - self.half[0]
        self.ys = (np.arange(self.n[1]) + 0.5) * (2 * self.half[1] / self.n[1]) - self.half[1]
        self.reset()

    def reset(self) -> None:
        self.height = np.zeros((self.n[1], self.n[0]), np.float32)  # (ny, nx) pile top above the floor
        self.placed: list[Spot] = []

    # -- geometry ------------------------------------------------------------------------------------
    def _to_cells(self, pts_box: np.ndarray) -> np.ndarray:
        return (pts_box + self.half) / (2 * self.half) * self.n - 0.5  # continuous cell coordinates (x, y)

    def _mask(self, corners_box: np.ndarray, centre_box=(0.0, 0.0), inflate_m: float = 0.0) -> np.ndarray:
        """(ny, nx) bool: the cells the footprint (corners about the origin) covers when centred at ``centre_box``."""
        c = np.asarray(corners_box, float)
        if inflate_m > 0:
            c = c + inflate_m * np.sign(c - c.mean(axis=0))
        pts = np.round(self._to_cells(c + np.asarray(centre_box, float)) * 16).astype(np.int32)
        m = np.zeros((self.n[1], self.n[0]), np.uint8)
        cv2.fillPoly(m, [pts.reshape(-1, 1, 2)], 1, lineType=cv2.LINE_8, shift=4)
        return m.astype(bool)

    def _kernel(self, corners_box: np.ndarray) -> np.ndarray:
        """The footprint as a dilation kernel (odd size, centred), at least one cell."""
        ext = np.abs(corners_box).max(axis=0)
        kx, ky = (np.ceil(ext / (2 * self.half / self.n)).astype(int) * 2 + 1)
        pts = corners_box / (2 * self.half / self.n) + np.array([kx // 2, ky // 2])
        k = np.zeros((ky, kx), np.uint8)
        cv2.fillPoly(k, [np.round(pts * 16).astype(np.int32).reshape(-1, 1, 2)], 1, lineType=cv2.LINE_8, shift=4)
        k[ky // 2, kx // 2] = 1
        return k

    # -- queries -------------------------------------------------------------------------------------
    def choose(self, axis_world, across_m: float, along_m: float) -> Spot:
        """The release point for a drug ``across_m`` x ``along_m`` carried with its jaw-closing line along
        ``axis_world`` (see the module docstring for the order of preference)."""
        best, best_key = None, None
        X, Y = np.meshgrid(self.xs, self.ys)
        a_box = self.R.T @ np.asarray(axis_world, float)
        t0 = -((np.arctan2(a_box[1], a_box[0]) + np.pi / 4) % (np.pi / 2) - np.pi / 4) if self.p.align else 0.0
        side = np.array([-self.arrival_box[1], self.arrival_box[0]])
        for turn_deg in self.p.turns_deg:
            t = t0 + np.deg2rad(turn_deg)
            c, s = np.cos(t), np.sin(t)
            axis = np.array([[c, -s], [s, c]]) @ np.asarray(axis_world, float)
            corners = footprint_corners(axis, across_m, along_m) @ self.R  # world -> box frame (rows)
            ext = np.abs(corners).max(axis=0)
            room = self.half - self.p.wall_margin_m - ext
            if np.any(room < 0):  # too long for the margins: the centre line of the box, margins shrunk
                room = np.maximum(room, 0.0)
            support = cv2.dilate(self.height, self._kernel(corners), borderType=cv2.BORDER_CONSTANT, borderValue=0)
            ok = (np.abs(X) <= room[0] + 1e-9) & (np.abs(Y) <= room[1] + 1e-9)
            ok &= X * self.to_tray_box[0] + Y * self.to_tray_box[1] <= self.p.toward_tray_m + 1e-9
            if not ok.any():  # room smaller than a cell: the cell nearest the centre
                ok = np.zeros_like(ok)
                ok[np.argmin(np.abs(self.ys)), np.argmin(np.abs(self.xs))] = True
            # upstream first: the footprint's downstream edge as far upstream as it goes (downstream first: its
            # upstream edge as far downstream), then its extent to one side
            reach = np.abs(corners @ self.arrival_box).max()
            sense = 1.0 if self.p.fill_from == "upstream" else -1.0
            u = sense * (X * self.arrival_box[0] + Y * self.arrival_box[1]) + reach
            w = X * side[0] + Y * side[1] + np.abs(corners @ side).max()
            level = np.floor(support / max(self.p.level_m, 1e-6))
            cell = float(self.p.cell_m)
            keys = np.stack([level, np.round(u / cell), np.round(w / cell), np.full_like(u, turn_deg != 0)], axis=-1)[ok]
            j = np.lexsort(keys.T[::-1])[0]
            key = tuple(keys[j])
            if best_key is None or key < best_key:
                iy, ix = np.argwhere(ok)[j]
                centre_box = np.array([self.xs[ix], self.ys[iy]])
                best_key = key
                best = Spot(self.R @ centre_box, float(t), float(support[iy, ix]), corners + centre_box)
        return best

    def record(self, spot: Spot, height_m: float, across_m: float | None = None) -> None:
        """A drug ``height_m`` tall was released at ``spot``: its footprint (``gap_m`` larger; ``across_m`` wide
        across the jaws where the jaw gap measured it) now stands on the pile there."""
        centre = spot.corners_box.mean(axis=0)
        corners = spot.corners_box - centre
        if across_m is not None:  # the footprint's side along the jaw line, re-scaled to the measured width
            e = corners[0] - corners[1]  # corners 0 -> 1 run across the jaws (``footprint_corners``)
            n = float(np.linalg.norm(e))
            if n > 1e-9:
                corners = corners + np.outer([1, -1, -1, 1], e / n * 0.5 * (float(across_m) - n))
        m = self._mask(corners, centre, self.p.gap_m)
        # it rests on the support under its own footprint: the gap around it overlaps its neighbours' gaps
        self.height[m] = np.maximum(self.height[m], spot.support_m + float(height_m))
        self.placed.append(spot)

    def max_top(self) -> float:
        """The highest recorded pile top above the box floor (0 for an empty box)."""
        return float(self.height.max())

    def sweep_clears(self, tcp_world: np.ndarray, hang_m: float, reach_m: float, place_xy, floor_z: float) -> bool:
        """Do the TCP points ``tcp_world`` (n, 3) inside the box keep the drug hanging ``hang_m`` below them
        ``sweep_clearance_m`` above the pile within ``reach_m``, away from the final descent to ``place_xy``?"""
        if self.max_top() <= 0 or not len(tcp_world):
            return True
        P = np.asarray(tcp_world, float)
        sweep = np.linalg.norm(P[:, :2] - np.asarray(place_xy, float)[:2], axis=1) > self.p.descent_radius_m
        if not sweep.any():
            return True
        pile = floor_z + self.local_top(P[sweep, :2], reach_m)
        return bool(np.all(P[sweep, 2] - hang_m >= pile + self.p.sweep_clearance_m))

    def local_top(self, xy_world: np.ndarray, radius_m: float) -> np.ndarray:
        """(n,) the pile top above the box floor within ``radius_m`` of each world x-y point (0 outside the box)."""
        pts = (np.atleast_2d(np.asarray(xy_world, float)) - self.centre) @ self.R
        out = np.zeros(len(pts))
        if not self.height.any():
            return out
        ys, xs = np.nonzero(self.height)
        cells = np.stack([self.xs[xs], self.ys[ys]], axis=1)
        h = self.height[ys, xs]
        for i, p in enumerate(pts):
            near = np.sum((cells - p) ** 2, axis=1) <= radius_m**2
            out[i] = float(h[near].max()) if near.any() else 0.0
        return out


def spot_for_grasp(packer: BoxPacker | None, axis_world, grasp_width_m: float | None, spec) -> Spot | None:
    """The release point in the box for a grasp, or None (``packer`` None: the fixed slots). The footprint is the
    grasp's width across the jaws (at least the drug's thinnest side, at most the 85 mm stroke) by the drug's
    length; ``axis_world`` is the jaws' axis at the place pose (``MotionPlanner.place_axis_world``)."""
    if packer is None:
        return None
    dims = sorted(np.asarray(spec.size_mm, float) / 1000) if spec is not None else [0.03, 0.06, 0.1]
    across = float(np.clip(grasp_width_m or dims[-2], dims[0], 0.085))
    return packer.choose(axis_world, across, dims[-1])


def record_release(packer: BoxPacker, spot: Spot, spec, jaw_gap_m: float | None) -> None:
    """The packer's memory of the drug just released at ``spot``: how it lies, from the jaw gap that held it
    (``lying_extent``: a box gripped across its thinnest side stands on its edge); 4 cm tall when unknown."""
    if spec is None or jaw_gap_m is None:
        packer.record(spot, 0.04)
        return
    across, _, height = lying_extent(spec.shape, np.asarray(spec.size_mm, float) / 1000, float(jaw_gap_m))
    packer.record(spot, height, across)


__all__ = [
    "FILL_FROM", "PLACE_SLOTS", "PLACE_SLOT_ORDERS", "SLOT_ORDERS", "BoxPacker", "PackingParams", "Spot",
    "footprint_corners", "lying_extent", "record_release", "spot_for_grasp",
]
