"""Benchmark the simulated UR5 cell (issue 10, robot half): MJCF FK error against the DH model, IK reachability
over the tray, pile reset time, tracking error along real tray -> box transfers and the simulation speed.

    python scripts/bench_sim_cell.py [--fk 10000] [--resets 10] [--piles 3] [--picks 3] [--out outputs/bench_sim_cell]

Transfers are oracle pick-and-places in a 10-drug pile: the simulator's best grasp (on top, collision free)
-> ``inference.grasp_pose.grasp_to_world`` -> IK -> approach, descend, close -> the 3-5-3 transfer (exact
optimiser, 250 mm/s TCP cap: grasp, lift-off, set-down above the box, place) with the drug held -> release
-> home. The tracking figure is the max TCP error of each transfer (executed MuJoCo TCP site against the DH
FK of the planned q(t)). Speed = simulated s / wall s over everything the arm does in the pile (render
time excluded: the camera renders only at capture). Writes cell.png (top camera + overview) and
tracking.png (TCP error along the first transfer) under --out.
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from inference.grasp_pose import Grasp2D, GraspPoseError, grasp_to_world  # noqa: E402
from inference.kinematics import UR5, IKError, choose_nearest, pose, rot_z, top_down  # noqa: E402
from inference.planner.planner import Planner, PlanningError, load_config  # noqa: E402
from inference.sim.cell import SimCell  # noqa: E402

import mujoco  # noqa: E402  isort: skip

FLIP = pose([0, 0, 0], rot_z(np.pi))


def load() -> str:
    return "load {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def ik_near(kin, T, ref):
    sols = np.concatenate([kin.inverse(T), kin.inverse(T @ FLIP)])
    return choose_nearest(sols, ref, -2 * np.pi, 2 * np.pi)


def bench_fk(cell: SimCell, n: int) -> None:
    m, d, arm = cell.model, cell.data, cell.arm
    qadr = [m.joint(j).qposadr[0] for j in arm.joints]
    flange, tcp = m.site(arm.flange_site).id, m.site(arm.tcp_site).id
    kin0, kin = UR5(), cell.layout.kinematics()
    saved = d.qpos.copy()
    q = np.random.default_rng(0).uniform(-2 * np.pi, 2 * np.pi, (n, 6))
    Tf = cell.T_world_base @ kin0.forward(q)
    Tt = cell.T_world_base @ kin.forward(q)
    ep = er = 0.0
    for i in range(n):
        d.qpos[qadr] = q[i]
        mujoco.mj_kinematics(m, d)
        ep = max(
            ep,
            np.linalg.norm(d.site_xpos[flange] - Tf[i, :3, 3]),
            np.linalg.norm(d.site_xpos[tcp] - Tt[i, :3, 3]),
        )
        er = max(er, np.abs(d.site_xmat[tcp].reshape(3, 3) - Tt[i, :3, :3]).max())
    d.qpos[:] = saved
    mujoco.mj_forward(m, d)
    print(
        f"FK  MJCF vs DH over {n} random q in [-2pi, 2pi]^6: max position error {ep:.2e} m (flange and TCP), "
        f"max rotation-matrix error {er:.2e}"
    )


def bench_reach(cell: SimCell) -> None:
    """Top-down IK over the tray floor: 1 cm grid inside the walls (1.5 cm margin), 3 TCP heights, 13 yaws;
    each reachable pose is also checked for robot contacts with the tray / table (MuJoCo, kinematic, jaws
    fully open: 85 mm + fingers, so poses within ~5 cm of a wall touch it at the low heights); and the box."""
    layout, kin = cell.layout, cell.layout.kinematics()
    sx, sy = cell.params.tray_size_m
    xs = np.arange(-sx / 2 + 0.015, sx / 2 - 0.015 + 1e-9, 0.01)
    ys = np.arange(-sy / 2 + 0.015, sy / 2 - 0.015 + 1e-9, 0.01)
    yaws = np.deg2rad(np.arange(-90, 91, 15))
    m, d, robot = cell.model, cell.data, cell.robot
    saved = d.qpos.copy()
    for z in (0.015, 0.04, 0.08):
        total = reach = free = 0
        for x in xs:
            for y in ys:
                for yaw in yaws:
                    total += 1
                    try:
                        q = ik_near(kin, layout.T_base_world @ pose([x, y, z], top_down(yaw)), layout.home)
                    except IKError:
                        continue
                    reach += 1
                    d.qpos[robot.tracker.qadr] = q
                    mujoco.mj_forward(m, d)
                    free += not robot.contact_pairs()
        print(
            f"IK  tray grid {len(xs)}x{len(ys)} points x {len(yaws)} yaws at TCP z = {z:.3f} m: reachable "
            f"{reach}/{total} ({100 * reach / total:.1f} %), of those free of robot-tray/table contact {free} "
            f"({100 * free / max(reach, 1):.1f} %)"
        )
    box = layout.box
    bx = np.arange(-box.inner_size_m[0] / 2 + 0.03, box.inner_size_m[0] / 2 - 0.03 + 1e-9, 0.02)
    total = reach = 0
    for x in bx:
        for y in bx:
            for yaw in yaws:
                p = box.T_world_box @ np.r_[x, y, layout.place_height_m, 1.0]
                total += 1
                try:
                    ik_near(kin, layout.T_base_world @ pose(p[:3], top_down(yaw)), layout.home)
                    reach += 1
                except IKError:
                    pass
    print(
        f"IK  box floor grid {len(bx)}x{len(bx)} x {len(yaws)} yaws at the release height "
        f"{layout.place_height_m} m: reachable {reach}/{total}"
    )
    d.qpos[:] = saved
    mujoco.mj_forward(m, d)


def bench_reset(cell: SimCell, n: int) -> None:
    """Reset time of 10-drug piles (random looks), and whether the arm at home shows in the camera image."""
    walls, drops, arm_px = [], [], []
    for seed in range(100, 100 + n):
        cell.reset(seed, n_drugs=10)
        walls.append(cell.reset_stats["wall_s"])
        drops.append(cell.reset_stats["settle_s"])
        mujoco.mj_forward(cell.model, cell.data)
        geom_map, _ = cell.renderer.segment_depth(cell.data)
        arm_px.append(int(np.isin(geom_map, np.flatnonzero(cell.robot._is_robot)).sum()))
    print(
        f"RESET 10-drug pile over {n} seeds: wall median {np.median(walls):.3f} s, max {np.max(walls):.3f} s "
        f"(drop settle {np.median(drops):.2f} simulated s median) [{load()}]"
    )
    print(
        f"VIEW arm/gripper pixels in the camera image at home (random looks, camera jitter): max {max(arm_px)}"
    )


def pick_and_place(cell: SimCell, planner: Planner, log: dict, rng: np.random.Generator) -> str:
    """One oracle pick-and-place; returns "" on success, else the reason. Appends transfer figures to log."""
    robot, layout = cell.robot, cell.layout
    kin = layout.kinematics()
    t0 = time.perf_counter()
    gt = [g for g in cell.ground_truth() if g["on_top"]]
    frame = cell.camera.capture()
    log["render_s"] = log.get("render_s", 0.0) + time.perf_counter() - t0
    cands = [(g, h) for g in gt for h in g["grasps"] if h["collision_free"] and h["on_top"]]
    if not cands:
        return "no oracle grasp"
    inst, h = max(cands, key=lambda c: c[0]["pose"]["position_m"][2])
    try:
        g3 = grasp_to_world(Grasp2D.from_meta(h), frame.depth_m, frame.K, frame.T_world_cam, inst["mask"])
        q_above = ik_near(kin, layout.T_base_world @ g3.pregrasp(0.10), robot.state().q)
        q_grasp = ik_near(kin, layout.T_base_world @ g3.T_world_tcp, q_above)
    except (GraspPoseError, IKError) as exc:
        return f"grasp pose / IK: {exc}"
    robot.open_gripper(g3.opening_m)
    for q in (q_above, q_grasp):
        res = robot.move_joints(q)
        if not res.ok:
            return f"approach: {res.reason}"
    robot.close_gripper()
    T_grasp = kin.forward(q_grasp)
    T_lift = T_grasp.copy()
    T_lift[2, 3] += layout.approach_height_m
    offset = np.r_[rng.uniform(-0.05, 0.05, 2), layout.place_height_m]  # spread the drops over the box floor
    T_place = pose(layout.box_centre_base + offset, top_down(rng.uniform(-np.pi / 2, np.pi / 2)))
    T_set = T_place.copy()
    T_set[2, 3] += layout.approach_height_m
    try:
        q_lift = ik_near(kin, T_lift, q_grasp)
        q_set = ik_near(kin, T_set, q_lift)
        q_place = ik_near(kin, T_place, q_set)
        traj = planner.plan(np.array([robot.state().q, q_lift, q_set, q_place]))
    except (IKError, PlanningError) as exc:
        return f"transfer plan: {exc}"
    t0 = time.perf_counter()
    res = robot.execute(traj)
    log["transfer"].append((res.max_tcp_error_m, traj.duration, time.perf_counter() - t0, res.sim_time_s))
    if "samples" not in log:
        log["samples"] = res.samples
    if not res.ok:
        return f"transfer: {res.reason}"
    held = cell.held_object()
    robot.open_gripper()
    robot.wait(0.3)
    res = robot.move_joints(layout.home)
    if not res.ok:
        return f"return: {res.reason}"
    if held != inst["group_id"] or held not in cell.objects_in_box():
        return f"not placed (held {held}, in box {cell.objects_in_box()})"
    return ""


def bench_transfers(cell: SimCell, piles: int, picks: int, out: Path) -> None:
    planner = Planner.from_config(load_config("exact", ["limits.tcp_speed.enabled=true"]))
    log: dict = {"transfer": []}
    rng = np.random.default_rng(0)
    sim_s = wall_s = 0.0
    outcomes = []
    for p in range(piles):
        cell.reset(200 + p, n_drugs=10)
        for _ in range(picks):
            sim_before, t_before = cell.sim_time_s, time.perf_counter()
            outcomes.append(pick_and_place(cell, planner, log, rng))
            sim_s += cell.sim_time_s - sim_before
            wall_s += time.perf_counter() - t_before
    render_s = log.get("render_s", 0.0)
    err = np.array([t[0] for t in log["transfer"]])
    dur = np.array([t[1] for t in log["transfer"]])
    tw = np.array([t[2] for t in log["transfer"]])
    ts = np.array([t[3] for t in log["transfer"]])
    ok = sum(o == "" for o in outcomes)
    print(
        f"PICK oracle pick-and-place in 10-drug piles: {ok}/{len(outcomes)} placed; failures: "
        f"{[o for o in outcomes if o] or 'none'}"
    )
    print(
        f"TRACK {len(err)} transfers (exact, 250 mm/s TCP cap, drug held): max TCP error median "
        f"{np.median(err) * 1000:.3f} mm, worst {err.max() * 1000:.3f} mm; planned duration median {np.median(dur):.2f} s"
    )
    print(
        f"SPEED transfers alone: {ts.sum():.1f} simulated s in {tw.sum():.2f} wall s = {ts.sum() / tw.sum():.1f}x "
        f"real time ({ts.sum() / 0.002 / tw.sum():.0f} steps/s) [{load()}]"
    )
    print(
        f"SPEED whole pick-and-place cycles: {sim_s:.1f} simulated s in {wall_s:.2f} wall s = "
        f"{sim_s / wall_s:.1f}x real time with the captures / ground-truth renders ({render_s:.2f} s of it), "
        f"{sim_s / (wall_s - render_s):.1f}x without (planning included)"
    )
    s = log.get("samples")
    if s is not None and len(s["t"]):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        e = np.linalg.norm(s["tcp"] - s["tcp_ref"], axis=1) * 1000
        fig, ax = plt.subplots(figsize=(7, 3))
        ax.plot(s["t"] - s["t"][0], e)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("|TCP - planned| [mm]")
        ax.set_title("Tracking error along a tray -> box transfer (drug held, 250 mm/s cap)")
        fig.tight_layout()
        fig.savefig(out / "tracking.png", dpi=100)
        plt.close(fig)


def bench_hold_speed(cell: SimCell) -> None:
    cell.reset(300, n_drugs=10)
    t0 = time.perf_counter()
    cell.robot.wait(5.0)
    w = time.perf_counter() - t0
    print(
        f"SPEED arm + gripper + settled 10-drug pile, arm holding: 5.0 simulated s in {w:.2f} wall s = "
        f"{5.0 / w:.1f}x real time ({2500 / w:.0f} steps/s) [{load()}]"
    )


def picture(cell: SimCell, out: Path) -> None:
    import cv2

    cell.reset(0, n_drugs=10)
    top = cell.camera.capture().rgb
    r = mujoco.Renderer(cell.model, 480, 640)
    cam = mujoco.MjvCamera()
    cam.lookat[:] = [-0.15, -0.25, 0.15]
    cam.distance, cam.azimuth, cam.elevation = 1.9, 35.0, -35.0
    mujoco.mj_forward(cell.model, cell.data)
    r.update_scene(cell.data, camera=cam)
    over = r.render()
    r.close()
    cv2.imwrite(str(out / "cell.png"), cv2.cvtColor(np.concatenate([top, over], 1), cv2.COLOR_RGB2BGR))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fk", type=int, default=10000)
    ap.add_argument("--resets", type=int, default=10)
    ap.add_argument("--piles", type=int, default=3)
    ap.add_argument("--picks", type=int, default=3)
    ap.add_argument("--out", default="outputs/bench_sim_cell")
    ap.add_argument(
        "--reach", action=argparse.BooleanOptionalAction, default=True, help="IK grid (slowest part)"
    )
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cell = SimCell.from_config()
    cell.reset(0, n_drugs=10)
    bench_fk(cell, args.fk)
    if args.reach:
        bench_reach(cell)
    bench_reset(cell, args.resets)
    bench_hold_speed(cell)
    bench_transfers(cell, args.piles, args.picks, out)
    picture(cell, out)
    print(f"pictures: {out / 'cell.png'}, {out / 'tracking.png'}")
    cell.close()


if __name__ == "__main__":
    main()
