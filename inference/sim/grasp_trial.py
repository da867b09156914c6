"""Physical grasp trials (issue 9): a data set scene rebuilt in MuJoCo from its ``meta.json`` poses, and one
pixel grasp executed by the free-floating parallel-jaw gripper of ``inference.sim.gripper``.

A trial: the pixel grasp becomes a 3-D top-down grasp with the scene's own ``depth.png``, ``K`` and
``T_world_cam`` (``inference.grasp_pose``, robust depth over the target's LabelMe mask); the gripper starts
open above everything, descends along the approach, closes (force-limited), lifts 10 cm and holds 1 s.
Success: the target is held between both pads at the end of the hold and rose at least ``min_lift_m``.

Failure reasons (``TrialResult.reason``; success gives ""):
  "no 3-D grasp: ..."        the pixel grasp has no valid depth / is off the image / is too wide;
  "collision on approach: X" a gripper contact with X (a neighbour, the tray, or the target itself when a
                             finger lands on it) above ``collision_force_n`` before the finger tips are
                             ``guarded_min_insertion_m`` below the seen surface (the descent is guarded: a
                             contact deeper than that stops it, and the jaws close there);
  "empty grasp"              the closed pads touch nothing;
  "wrong object: X"          the pads hold X but not the target;
  "slipped"                  the target was touched after closing but is not held (or not lifted) at the end.

CLI (debugging): ``python -m inference.sim.grasp_trial scene_dir=data/synth/v2/scene_000000 group_id=3
[grasp=0] [out=outputs/trial.png]`` runs the meta.json grasp ``grasp`` of instance ``group_id`` (default: its
first positive) and writes a PNG strip of the trial (start, at the grasp, closed, lifted, end).
"""

from __future__ import annotations

import functools
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import yaml

from datasets.errors import DataError
from inference.grasp_pose import Grasp2D, Grasp3D, GraspPoseError, grasp_to_world
from inference.sim.gripper import (
    DEFAULT_CONFIG,
    GripperHandle,
    GripperIO,
    GripperParams,
    add_gripper,
    load_gripper_params,
)
from sim_datagen.catalog import DrugSpec, load_catalog
from sim_datagen.cell import CellParams, body_name, build_cell_spec, scene_from_meta

import mujoco  # noqa: E402  isort: skip


@dataclass
class TrialParams:
    settle_s: float = 0.2  # the rebuilt scene runs this long before the trial (drift is measured)
    clearance_m: float = 0.02  # start: finger tips this far above the highest object
    approach_height_m: float = 0.08  # ... and at least this far above the grasp
    approach_speed_mps: float = 0.1
    open_s: float = 0.1
    close_s: float = 0.5
    lift_m: float = 0.10
    lift_speed_mps: float = 0.1
    hold_s: float = 1.0
    # total opening beyond the object width: the cell's (conf/pipeline/paper.yaml grasp.margin_m), so a trial
    # executes a grasp as the UR5 cell would; 10 mm until stop 31 (test_trial_margin_is_the_cells)
    margin_m: float = 0.006
    use_mask: bool = True  # robust depth and jaw centring on the target's LabelMe mask
    fixed_insertion_m: float | None = (
        None  # None: tips as deep as the depth under the fingers allows (<= 30 mm)
    )
    collision_force_n: float = 5.0  # a gripper contact above this on the approach stops the descent
    guarded: bool = True  # ... and the jaws close there if the tips are guarded_min_insertion_m deep
    guarded_min_insertion_m: float = 0.008  # (tips below the seen surface); else "collision on approach"
    guarded_backoff_m: float = 0.001  # back off this much after the stop
    min_lift_m: float = 0.05
    check_every: int = 5  # contact checks every this many steps on the approach


@dataclass
class SceneInfo:
    scene_dir: Path
    meta: dict
    gripper: GripperHandle
    io: GripperIO
    body_of: dict[int, int]  # group_id -> MuJoCo body id
    spec_of: dict[int, DrugSpec]
    K: np.ndarray
    T_world_cam: np.ndarray
    drift_m: dict[int, float] = field(default_factory=dict)  # per group: |pos - meta pos| after settling


@dataclass
class TrialResult:
    success: bool
    reason: str
    lift_m: float = 0.0  # target rise between closing and the end of the hold
    slip_m: float = 0.0  # target displacement in the TCP frame over lift + hold
    scene_dir: str = ""
    group_id: int = 0
    target_class: str = ""
    opening_m: float = 0.0  # jaw gap at the end
    grasp3d: Grasp3D | None = None
    max_drift_m: float = 0.0  # rebuilt scene drift after settling (all objects)
    stopped_above_m: float = 0.0  # guarded descent: stopped this far above the planned grasp
    approach_contact: str = ""  # ... at a contact with this
    sim_s: float = 0.0
    wall_s: float = 0.0

    def to_dict(self) -> dict:
        out = {k: v for k, v in self.__dict__.items() if k != "grasp3d"}
        if self.grasp3d is not None:
            out["grasp_position_world"] = [float(x) for x in self.grasp3d.position_world]
            out["grasp_yaw_rad"] = float(self.grasp3d.yaw_rad)
            out["grasp_opening_m"] = float(self.grasp3d.opening_m)
            out["grasp_insertion_m"] = float(self.grasp3d.insertion_m)
        return out


def _read_meta(scene_dir: Path) -> dict:
    path = scene_dir / "meta.json"
    if not path.is_file():
        raise DataError(
            f"{path} not found: scene_dir must be a sim_datagen scene folder (meta.json, depth.png)"
        )
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise DataError(f"{path}: not valid JSON ({e}); regenerate the scene") from e


def _stamp(path: Path) -> tuple[str, int]:
    """(path, mtime) as a cache key: an edited file is read again."""
    return str(path), path.stat().st_mtime_ns if path.is_file() else -1


@functools.lru_cache(maxsize=16)
def _cell_params_cached(path: str, _mtime: int) -> CellParams:
    if _mtime < 0:
        return CellParams()
    sim = (yaml.safe_load(Path(path).read_text()) or {}).get("sim", {}) or {}
    keys = set(CellParams.__dataclass_fields__)
    return CellParams(**{k: tuple(v) if isinstance(v, list) else v for k, v in sim.items() if k in keys})


@functools.lru_cache(maxsize=16)
def _catalog_cached(path: str, _mtime: int) -> dict[str, DrugSpec]:
    return {s.short: s for s in load_catalog(path if _mtime >= 0 else None)}


@functools.lru_cache(maxsize=4)
def _gripper_cached(path: str, _mtime: int) -> GripperParams:
    return load_gripper_params(path)


def _cell_params(root: Path) -> CellParams:
    """The data set's cell config (``datagen_config.yaml`` ``sim``; defaults without one). Cached."""
    return _cell_params_cached(*_stamp(root / "datagen_config.yaml"))


def _catalog(root: Path) -> dict[str, DrugSpec]:
    """The data set's own ``catalog.yaml`` (the default catalog without one). Cached."""
    return _catalog_cached(*_stamp(root / "catalog.yaml"))


def read_depth_m(scene_dir: Path) -> np.ndarray:
    """depth.png (uint16 mm, 0 = invalid) -> float32 metres with NaN where invalid."""
    path = Path(scene_dir) / "depth.png"
    mm = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if mm is None or mm.ndim != 2:
        raise DataError(f"{path}: missing or not a single-channel 16-bit depth PNG")
    z = mm.astype(np.float32) / 1000.0
    z[mm == 0] = np.nan
    return z


def target_mask(scene_dir: Path, group_id: int, shape: tuple[int, int]) -> np.ndarray | None:
    """The visible mask of instance ``group_id`` from the scene's LabelMe polygons (None if it has none)."""
    path = Path(scene_dir) / f"{Path(scene_dir).name}.json"
    if not path.is_file():
        return None
    doc = json.loads(path.read_text())
    mask = np.zeros(shape, np.uint8)
    for s in doc.get("shapes", []):
        if s.get("group_id") == group_id and s.get("shape_type") == "polygon":
            cv2.fillPoly(mask, [np.round(np.asarray(s["points"], float)).astype(np.int32)], 1)
    return mask.astype(bool) if mask.any() else None


def rebuild_scene(
    scene_dir: str | Path,
    gripper_params: GripperParams | None = None,
    settle_s: float = 0.2,
) -> tuple[mujoco.MjModel, mujoco.MjData, SceneInfo]:
    """The scene from its meta.json poses (``sim_datagen.cell.build_cell_spec``, the data set's own catalog
    and cell config) plus the free gripper parked above everything; runs ``settle_s`` and records how far
    each object drifted from its meta.json position (``info.drift_m``)."""
    scene_dir = Path(scene_dir)
    meta = _read_meta(scene_dir)
    root = scene_dir.parent
    placements, look = scene_from_meta(meta, _catalog(root), f"{scene_dir}/meta.json")
    T_cam = np.asarray(meta["camera"]["T_world_cam"], float)
    spec = build_cell_spec(placements, _cell_params(root), look)
    gp = gripper_params or _gripper_cached(*_stamp(DEFAULT_CONFIG))
    top = max((pl.pos[2] + pl.spec.bounding_radius_m for pl in placements), default=0.0)
    handle = add_gripper(spec, params=gp, pos=(0.0, 0.0, top + 0.05 + gp.tcp_offset_m + gp.pad_height_m))
    model = spec.compile()
    data = mujoco.MjData(model)
    io = handle.bind(model, data)
    io.set_opening_now(gp.stroke_m)
    body_of = {
        k: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body_name(k))
        for k in range(1, len(placements) + 1)
    }
    mujoco.mj_step(model, data, int(round(settle_s / model.opt.timestep)))
    drift = {
        k: float(np.linalg.norm(data.xpos[b] - np.asarray(placements[k - 1].pos))) for k, b in body_of.items()
    }
    info = SceneInfo(
        scene_dir=scene_dir,
        meta=meta,
        gripper=handle,
        io=io,
        body_of=body_of,
        spec_of={k: pl.spec for k, pl in enumerate(placements, start=1)},
        K=np.asarray(meta["camera"]["K"], float),
        T_world_cam=T_cam,
        drift_m=drift,
    )
    return model, data, info


def _name_of(model: mujoco.MjModel, geom: int, info: SceneInfo) -> str:
    body = int(model.geom_bodyid[geom])
    for k, b in info.body_of.items():
        if b == body:
            return f"{body_name(k)} ({info.spec_of[k].short})"
    return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, geom) or f"geom {geom}"


def _move(model, data, io: GripperIO, T_from, T_to, speed, on_step=None, check_every=5):
    """Min-jerk straight-line TCP move; ``on_step()`` (every ``check_every`` steps) may return a reason to stop."""
    dist = float(np.linalg.norm(T_to[:3, 3] - T_from[:3, 3]))
    n = max(1, int(math.ceil(dist / speed / model.opt.timestep)))
    T = T_to.copy()
    for i in range(1, n + 1):
        s = i / n
        s = s * s * s * (10 - 15 * s + 6 * s * s)
        T[:3, 3] = T_from[:3, 3] + (T_to[:3, 3] - T_from[:3, 3]) * s
        io.set_tcp_target(T)
        mujoco.mj_step(model, data)
        if on_step is not None and i % check_every == 0:
            why = on_step()
            if why:
                return why
    return None


def _pad_bodies(model, data, io: GripperIO) -> tuple[set[int], set[int]]:
    """Bodies each pad touches."""
    sets: tuple[set[int], set[int]] = (set(), set())
    for c in data.contact[: data.ncon]:
        for k, pad in enumerate(io.pad_ids):
            if c.geom1 == pad:
                sets[k].add(int(model.geom_bodyid[c.geom2]))
            elif c.geom2 == pad:
                sets[k].add(int(model.geom_bodyid[c.geom1]))
    return sets


def run_trial(
    scene_dir: str | Path,
    group_id: int,
    grasp: Grasp2D,
    *,
    params: TrialParams | None = None,
    gripper_params: GripperParams | None = None,
    frames: list | None = None,
) -> TrialResult:
    """Execute pixel grasp ``grasp`` on instance ``group_id`` of the scene (see the module docstring).
    ``frames``: a list to receive ``(label, model, data copy)`` at the key moments (for pictures)."""
    t0 = time.perf_counter()
    p = params or TrialParams()
    scene_dir = Path(scene_dir)
    model, data, info = rebuild_scene(scene_dir, gripper_params, p.settle_s)
    if group_id not in info.body_of:
        raise DataError(f"{scene_dir}: no instance with group_id {group_id} (1..{len(info.body_of)})")
    io, gp = info.io, info.gripper.params
    target = info.body_of[group_id]
    res = TrialResult(
        False,
        "",
        scene_dir=str(scene_dir),
        group_id=group_id,
        target_class=info.spec_of[group_id].short,
        max_drift_m=max(info.drift_m.values(), default=0.0),
    )

    def done(reason: str, success: bool = False) -> TrialResult:
        res.success, res.reason = success, reason
        res.opening_m = io.opening()
        res.sim_s = float(data.time)
        res.wall_s = time.perf_counter() - t0
        return res

    def snap(label: str) -> None:
        if frames is not None:
            frames.append((label, model, _copy_data(model, data)))

    depth = read_depth_m(scene_dir)
    try:
        g3 = grasp_to_world(
            grasp,
            depth,
            info.K,
            info.T_world_cam,
            mask=target_mask(scene_dir, group_id, depth.shape) if p.use_mask else None,
            margin_m=p.margin_m,
            stroke_m=gp.stroke_m,
            jaw=gp.jaw_geometry(fixed_insertion_m=p.fixed_insertion_m),
        )
    except GraspPoseError as e:
        return done(f"no 3-D grasp: {e}")
    res.grasp3d = g3
    # start: open, above everything along the approach line
    top = max(float(data.xpos[b][2]) + info.spec_of[k].bounding_radius_m for k, b in info.body_of.items())
    start_z = max(g3.position_world[2] + p.approach_height_m, top + p.clearance_m + gp.pad_height_m / 2)
    T_start = g3.pregrasp(start_z - g3.position_world[2])
    io.place(T_start)
    io.set_opening_now(g3.opening_m)
    mujoco.mj_step(model, data, max(1, int(round(p.open_s / model.opt.timestep))))
    snap("start")

    def approach_check() -> str | None:
        for mine, other, force in io.contacts():
            if force > p.collision_force_n:
                part = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, mine).removeprefix(
                    f"{info.gripper.name}_"
                )
                return (
                    f"collision on approach: {_name_of(model, other, info)} with the {part} ({force:.1f} N)"
                )
        return None

    why = _move(model, data, io, T_start, g3.T_world_tcp, p.approach_speed_mps, approach_check, p.check_every)
    if why:
        # guarded descent: stop at the contact; close there if the tips are deep enough beside the target
        reached = float(g3.surface_world[2]) - (io.tcp_pose()[2, 3] - gp.pad_height_m / 2)
        if not p.guarded or reached < p.guarded_min_insertion_m:
            snap("collision")
            return done(why)
        res.stopped_above_m = float(io.tcp_pose()[2, 3] - g3.position_world[2])
        res.approach_contact = why.removeprefix("collision on approach: ")
        T_stop = io.tcp_pose()
        T_stop[:3, :3] = g3.T_world_tcp[:3, :3]
        T_stop[2, 3] += p.guarded_backoff_m
        io.set_tcp_target(T_stop)
        mujoco.mj_step(model, data, 10)
    snap("at grasp")
    io.close()
    mujoco.mj_step(model, data, int(round(p.close_s / model.opt.timestep)))
    snap("closed")
    left, right = _pad_bodies(model, data, io)
    drugs = set(info.body_of.values())
    touched = (left | right) & drugs
    if target not in touched:
        others = sorted(left & right & drugs)
        if others:
            return done(f"wrong object: {_name_of(model, int(model.body_geomadr[others[0]]), info)}")
        return done("empty grasp")
    z0 = float(data.xpos[target][2])
    T_tcp0 = io.tcp_pose()
    rel0 = np.linalg.solve(T_tcp0, np.r_[data.xpos[target], 1.0])[:3]
    T_lift = g3.T_world_tcp.copy()
    T_lift[2, 3] += p.lift_m
    _move(model, data, io, g3.T_world_tcp, T_lift, p.lift_speed_mps)
    snap("lifted")
    mujoco.mj_step(model, data, int(round(p.hold_s / model.opt.timestep)))
    snap("end")
    rel1 = np.linalg.solve(io.tcp_pose(), np.r_[data.xpos[target], 1.0])[:3]
    res.lift_m = float(data.xpos[target][2]) - z0
    res.slip_m = float(np.linalg.norm(rel1 - rel0))
    if io.holds(target) and res.lift_m >= p.min_lift_m:
        return done("", success=True)
    return done("slipped")


def _copy_data(model, data) -> mujoco.MjData:
    d = mujoco.MjData(model)
    d.qpos[:], d.qvel[:], d.ctrl[:] = data.qpos, data.qvel, data.ctrl
    d.time = data.time
    mujoco.mj_forward(model, d)
    return d


def _trial_star(item) -> TrialResult:
    scene_dir, group_id, grasp, params = item
    try:
        return run_trial(scene_dir, group_id, grasp, params=params)
    except (DataError, OSError) as e:
        return TrialResult(False, f"bad scene: {e}", scene_dir=str(scene_dir), group_id=group_id)


def run_trials(
    items: list[tuple[str | Path, int, Grasp2D]],
    workers: int = 1,
    progress: bool = True,
    params: TrialParams | None = None,
) -> list[TrialResult]:
    """Run ``(scene_dir, group_id, Grasp2D)`` trials, in order; a bad scene becomes a failed result with
    reason "bad scene: ..." and the rest still run. ``workers > 1`` uses a process pool."""
    from tqdm import tqdm

    jobs = [(s, g, gr, params) for s, g, gr in items]
    bar = tqdm(total=len(jobs), desc="grasp trials", unit="trial", disable=not progress)
    out: list[TrialResult] = []
    if workers <= 1:
        for j in jobs:
            out.append(_trial_star(j))
            bar.update()
            bar.set_postfix(success=f"{sum(r.success for r in out) / len(out):.3f}")
    else:
        import multiprocessing as mp

        with mp.get_context("spawn").Pool(workers) as pool:
            for r in pool.imap(_trial_star, jobs):
                out.append(r)
                bar.update()
    bar.close()
    return out


def first_positive(inst: dict) -> int | None:
    """Index of the centre-most positive grasp (``on_top`` and ``collision_free``) of a meta.json instance."""
    pos = [i for i, g in enumerate(inst["grasps"]) if g["on_top"] and g["collision_free"]]
    if not pos:
        return None
    return pos[len(pos) // 2]


def main(argv: list[str] | None = None) -> int:
    from inference.sim.trial_viz import render_strip

    args = dict(a.split("=", 1) for a in (argv if argv is not None else sys.argv[1:]))
    unknown = set(args) - {"scene_dir", "group_id", "grasp", "out"}
    if unknown or "scene_dir" not in args or "group_id" not in args:
        print(
            "usage: python -m inference.sim.grasp_trial scene_dir=DIR group_id=K [grasp=I] [out=PNG]"
            + (f"  (unknown keys {sorted(unknown)})" if unknown else ""),
            file=sys.stderr,
        )
        return 2
    scene_dir, gid = Path(args["scene_dir"]), int(args["group_id"])
    inst = _read_meta(scene_dir)["instances"][gid - 1]
    gi = int(args["grasp"]) if "grasp" in args else first_positive(inst)
    if gi is None or gi >= len(inst["grasps"]):
        print(f"{scene_dir}: instance {gid} has no grasp {args.get('grasp', '(positive)')}", file=sys.stderr)
        return 1
    frames: list = []
    r = run_trial(scene_dir, gid, Grasp2D.from_meta(inst["grasps"][gi]), frames=frames)
    print(json.dumps(r.to_dict(), indent=1))
    out = Path(args.get("out", "outputs/grasp_trial.png"))
    render_strip(frames, out, r)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
