"""The clear-the-tray loop (the VGN / GIGA clutter-removal protocol, REFERENCE.md) and prescription orders.

One episode: reset the cell with a dropped pile, then repeat -- capture and perceive, choose a target and its
grasp, plan, approach, close, transfer, check, release, retreat -- re-perceiving after every attempt. It ends
when the tray is empty, the order is filled, nothing graspable is found (``perceive_retries`` + 1 captures in a
row), after ``max_consecutive_failures`` (2) failed attempts in a row, or at ``max_attempts``.

Success is judged by the simulator, never by the pipeline: the drug was between the fingers from the grasp to
the set-down point (lifted >= ``min_lift_m``, 5 cm, at the transfer's highest point), its class is the one wanted (a class check of the
lifted drug before it is released: a wrong drug is carried back to the tray, never into the box), and it ends
inside the dispensing box.

Every failure is recorded with its cause and the loop goes on (``Attempt.cause``): ``ik_failure``,
``plan_infeasible``, ``bad_depth``, ``model_returned_nothing`` / ``no_instance``, ``no_grasp``,
``grasp_missed`` (nothing between the fingers after closing), ``slip_drop`` (lost during the lift or the
transfer), ``collision`` / ``tracking`` (the robot stopped a motion), ``wrong_class``, ``not_in_box``. A target
that failed to plan is skipped on the next attempt, and a grasp that missed or slipped is not tried again
(``Pipeline.choose_target(avoid=...)``) until an attempt succeeds. When nothing is graspable, a push (``inference.push``)
slides a blocked drug off the wall and the loop looks again. An unexpected exception ends the episode (cause
``error: ...`` with the traceback in the log), never the run.
"""

from __future__ import annotations

import time
import traceback
from dataclasses import asdict

import numpy as np

from .box_packing import record_release, spot_for_grasp
from .episode_records import Attempt, EpisodeResult, classify
from .grasp_pose import GraspPoseError, pile_top_z
from .kinematics import IKError
from .motion import TimeWindow
from .orders import Order
from .pipeline import NothingFound, Pipeline, Target
from .planner.planner import PlanningError
from .planner.trajectory353 import Trajectory
from .push import PushParams, park_pose_base, push_attempt


class EpisodeRunner:
    """Runs episodes on one cell with one pipeline; writes attempt lines through ``log`` (a callable)."""

    def __init__(self, cell, pipeline: Pipeline, cfg, log=None, recorder_factory=None):
        self.cell, self.pipe, self.motion = cell, pipeline, pipeline.motion
        self.robot = pipeline.robot
        self._stopped_on_contact = False  # the last motion was a guarded stop (``_run``)
        self.cfg = cfg
        ep = cfg.get("episode") or {}
        self.n_drugs = int(ep.get("n_drugs", 10))
        self.max_failures = int(ep.get("max_consecutive_failures", 2))
        self.perceive_retries = int(ep.get("perceive_retries", 2))
        self.max_attempts = int(ep.get("max_attempts", 0)) or 2 * self.n_drugs + 5
        self.min_lift_m = float(ep.get("min_lift_m", 0.05))
        self.settle_s = float(ep.get("release_settle_s", 0.4))
        self.recover_to_park = bool(ep.get("recover_to_park", False))  # a miss or slip over the tray: the park pose
        self.log = log or (lambda record: None)
        self.recorder_factory = recorder_factory
        self.faults = pipeline.faults
        self.push = PushParams.from_config((cfg.get("pipeline") or {}).get("push"))
        self.last_grasp3d = None  # the Grasp3D of the current attempt (a missed one is not tried again)
        self.spot = None  # the release point of the current attempt (inference.box_packing.Spot)

    # -- simulator judgements (the cell is the referee) ---------------------------------------------
    def _class_of(self, gid: int | None) -> str | None:
        return None if gid is None else self.classes.get(int(gid))

    def _held_now(self, candidate: int | None, opening_m: float) -> int | None:
        """The drug between the fingers: the simulator's contact test (both pads touch it), or -- when that
        flickers for a frame -- the ``candidate`` drug whose centre moves with the TCP (within 6 cm) while the
        jaws are held open by something (gap > 3 mm)."""
        held = self.cell.held_object()
        if held is not None:
            return held
        if opening_m <= 0.003:
            return None
        tcp = (self.motion.T_world_base @ self.robot.state().T_base_tcp)[:3, 3]
        pos = self.cell.drug_positions()
        ids = [candidate] if candidate is not None else list(range(1, len(pos) + 1))
        near = [(float(np.linalg.norm(pos[k - 1] - tcp)), k) for k in ids]
        d, k = min(near) if near else (np.inf, None)
        return k if d < 0.06 else None

    def _hold(self, seconds: float):
        """Stay still ``seconds`` (a zero-motion trajectory through the exact check) so physics runs on."""
        q = self.robot.state().q
        traj = Trajectory.from_durations(np.full(3, seconds / 3.0), np.stack([q] * 4))
        return self.robot.execute(traj)

    def _recover(self, rec, to_park: bool = False) -> None:
        """After a failed motion: open, and go back to the capture posture with a checked plan (``to_park``, with
        ``recover_to_park``: over the tray, to the push's park pose beside it, nearer the next grasp)."""
        self.robot.open_gripper(None)
        q = self.robot.state().q
        park = park_pose_base(self.motion, q, self.push) if to_park and self.recover_to_park else None
        try:
            goal = park if park is not None else self.motion.kin.forward(self.home)
            traj, _ = self.motion.move_to(q, goal, "recovery")
            res = self.robot.execute(traj)
            rec.motion("recovery", traj, res)
            if res.ok:
                return
        except (IKError, PlanningError) as err:
            rec.event(f"recovery plan failed: {err}")
        res = self.robot.move_joints(self.home)
        rec.event(f"recovery by move_joints: ok={res.ok} {res.reason}")

    # -- one attempt --------------------------------------------------------------------------------
    def _perceive(self, rec, blocked: set, order: Order | None):
        def exclude(inst):
            if inst.group_id is not None and inst.group_id in blocked:
                return True
            return order is not None and not order.wants(inst.class_name)

        return self.pipe.perceive(exclude=exclude)

    def _attempt(self, a: Attempt, rec, blocked: set, order: Order | None, failed: list | None = None) -> None:
        t0 = time.perf_counter()
        self.last_grasp3d = None
        p = self._perceive(rec, blocked, order)
        a.timings_ms.update(p.timings_ms)
        try:
            target, tm = self.pipe.choose_target(p, reference_yaw=self.pipe.reference_yaw(), avoid=failed or ())
            self.last_grasp3d = target.grasp3d
        except NothingFound as err:
            err.perception = p  # what a push (inference.push) chooses from
            raise
        a.timings_ms.update(tm)
        a.kind = "grasp"
        a.target_class = target.instance.class_name if target.instance is not None else None
        a.target_group = target.instance.group_id if target.instance is not None else None
        a.grasp_source = target.source
        rec.perception(p, target)
        T_grasp = self.motion.grasp_pose_world(target.grasp3d.T_world_tcp)
        if self.faults is not None and self.faults.fire("collision"):
            T_grasp = T_grasp.copy()
            T_grasp[2, 3] -= self.faults.collision_depth_m + max(0.0, T_grasp[2, 3] - self.motion.floor_z)
        t1 = time.perf_counter()
        try:
            if self.faults is not None and self.faults.fire("ik"):
                raise IKError("IK: fault injected (faults.ik)")
            spec = self.pipe.selector.specs.get(a.target_class or "")
            size = max(spec.size_mm) / 1000 if spec is not None else None
            slot = len(self.cell.objects_in_box())
            tray, pile = self.pipe.tray_size_m, None
            if self.motion.p.shape_end_ratio != 1.0 and tray is not None and target.instance is not None:
                pile = pile_top_z(p.frame, np.asarray(tray, float) / 2, target.instance.mask)  # the flattened paths
            self.spot = spot_for_grasp(self.motion.packer, self.motion.place_axis_world(T_grasp),
                                       target.grasp3d.width_m, spec)
            plan = self.motion.pick(self.robot.state().q, T_grasp, drug_size_m=size, slot=slot, pile_top_z=pile,
                                    spot=self.spot)
            if self.faults is not None and self.faults.fire("plan"):
                raise PlanningError("planner: fault injected (faults.plan)")
        finally:
            a.timings_ms["ik_plan"] = (time.perf_counter() - t1) * 1e3
        a.plan = {
            k: {
                "duration_s": plan.durations[k],
                "plan_wall_s": plan.plan_wall_s[k],
                "waypoints": np.round(plan.waypoints[k], 6).tolist(),
            }
            for k in plan.durations
        }
        a.timings_ms["perception_total"] = (t1 - t0) * 1e3
        rec.plan(plan)
        self._execute(a, rec, target, plan, order)

    def _run(self, a, rec, name, traj, stop_error_m: float | None = None) -> bool:
        res = self.robot.execute(traj, stop_error_m=stop_error_m)
        self._stopped_on_contact = res.stopped_on_contact
        rec.motion(name, traj, res)
        if not res.ok:
            a.cause = "collision" if res.collision else "tracking"
            a.detail = f"{name}: {res.reason}"
        return res.ok

    def _execute(self, a: Attempt, rec, target: Target, plan, order: Order | None) -> None:
        a.executed = True
        t_exec = time.perf_counter()
        robot = self.robot
        # the jaws narrow to the grasp opening at the approach's highest point, well clear of the drugs already in
        # the box (the approach starts at the place pose, fingers open) and of the pile
        ap = plan.approach
        t_high = self.motion.highest_time(ap, 0.0, float(ap.knots[2])) if hasattr(ap, "knots") else 0.0
        for w0, w1 in ((0.0, t_high), (t_high, ap.duration)):
            if w0 == t_high:
                getattr(robot, "command_gripper", robot.open_gripper)(target.grasp3d.opening_m)
            if w1 - w0 > 1e-6 and not self._run(a, rec, "approach", TimeWindow(ap, w0, w1, settle=w1 == ap.duration)):
                self._recover(rec)
                return
        robot.open_gripper(target.grasp3d.opening_m)  # (there already: returns at once)
        if hasattr(self.cell, "grasp_truth"):
            a.truth = self.cell.grasp_truth(self.motion.T_world_base @ robot.state().T_base_tcp)
        opening = robot.close_gripper()
        held = self._held_now(target.instance.group_id if target.instance is not None else None, opening)
        if held is None:
            # the pads press into each other when they close on nothing: a fully closed gripper reads below 0
            gap = "fully closed" if opening <= 0.0 else f"jaw gap {opening * 1000:.1f} mm"
            a.cause, a.detail = "grasp_missed", f"nothing between the fingers after closing ({gap})"
            rec.event(a.cause)
            self._recover(rec, to_park=True)
            return
        a.jaw_gap_m = float(opening)
        named, why = self.pipe.class_from_jaw_gap(a.target_class, opening)
        if named != a.target_class:  # the jaws measured another drug than the segmenter named
            a.perceived_class, a.target_class = a.target_class, named
            rec.event("re-named by the jaw gap: " + why)
        q_now = robot.state().q  # closing on the drug may nudge the wrist: the transfer starts where the arm is
        if np.abs(q_now - plan.waypoints["transfer"][0]).max() > 0.005:
            wp = plan.waypoints["transfer"].copy()
            wp[0] = q_now
            plan.transfer, plan.plan_wall_s["transfer"] = self.motion.plan(wp, "transfer")
        tr = plan.transfer
        t_lift = float(tr.knots[1]) if hasattr(tr, "knots") else tr.duration / 4
        t_set = float(tr.knots[2]) if hasattr(tr, "knots") else tr.duration * 3 / 4
        z0 = self.cell.drug_positions()[held - 1][2]
        t_apex = self.motion.highest_time(tr, t_lift, t_set)  # the lift is judged where the TCP is highest
        cuts = [(0.0, t_lift, "the lift-off"), (t_lift, t_apex, "the rise"), (t_apex, t_set, "the carry")]
        t_drop = None
        if self.faults is not None and self.faults.fire("slip"):
            t_drop = float(np.random.default_rng([a.episode_seed, a.index]).uniform(0.3, 0.9) * t_lift)
            cuts = [(0.0, t_drop, "the lift-off"), (t_drop, t_lift, "the lift-off"), *cuts[1:]]
        lost, t_end = "", t_set
        for w0, w1, phase in cuts:
            if w0 == t_drop:
                robot.open_gripper(None)  # the injected slip: the jaws open during the lift
                rec.event("fault: the jaws open during the lift (faults.slip)")
            if w1 - w0 < 1e-6:
                continue
            if not self._run(a, rec, "transfer", TimeWindow(tr, w0, w1)):
                self._recover(rec)
                return
            held = self._held_now(held, self.robot.state().gripper_opening_m)
            if held is None:
                lost, t_end = phase, w1
                break
            if w1 == t_apex:
                a.lift_m = float(self.cell.drug_positions()[held - 1][2] - z0)
        a.held_group, a.held_class = held, self._class_of(held)
        if held is None or (a.lift_m is not None and a.lift_m < self.min_lift_m):
            a.cause = "slip_drop"
            a.detail = f"lost from the fingers during {lost}" if held is None else f"lift {a.lift_m:.3f} m"
            rec.event(a.cause + ": " + a.detail)
            if held is None and t_end <= t_apex and self.recover_to_park:  # lost over the tray: not to the box
                return self._recover(rec, to_park=True)
            if not self._run(a, rec, "transfer", TimeWindow(tr, t_end, tr.duration, settle=True)):
                self._recover(rec)
                return
            self._retreat(a, rec, plan)
            return
        wanted = a.target_class if order is None else None
        ok_class = (
            order.wants(a.held_class) if order is not None else (wanted is None or a.held_class == wanted)
        )
        guard = self.motion.p.set_down_guard_m or None  # the set-down: place "until contact" when asked for
        if not self._run(a, rec, "transfer", TimeWindow(tr, t_set, tr.duration, settle=True), stop_error_m=guard):
            self._recover(rec)
            return
        stopped = self._stopped_on_contact
        if stopped:
            rec.event("set-down stopped on contact in the box: released there")
            a.detail = "set-down stopped on contact, released there"
        if not ok_class:
            a.cause = "wrong_class"
            a.detail = (
                f"lifted a {a.held_class}, wanted {wanted or sorted(order.unfilled())}; returned to the tray"
            )
            rec.event(a.cause + ": " + a.detail)
            self._return_to_tray(a, rec)
            return
        getattr(robot, "command_gripper", robot.open_gripper)(None)  # the release: the jaws open while it falls
        self._hold(self.settle_s)
        if not stopped:  # a guarded stop holds above the place pose: the next approach rises from there
            self._retreat(a, rec, plan)
        if self.spot is not None:  # the packer's memory (a spot comes only from it): released there
            spec = self.pipe.selector.specs.get(a.held_class or "")
            record_release(self.motion.packer, self.spot, spec, a.jaw_gap_m)
        in_box = set(self.cell.objects_in_box())
        if held in in_box:
            a.success = True
            if order is not None:
                order.add(a.held_class)
        else:
            a.cause = a.cause or "not_in_box"
            a.detail = a.detail or "released above the box but it did not end inside"
        a.timings_ms["execute_wall"] = (time.perf_counter() - t_exec) * 1e3

    def _retreat(self, a, rec, plan) -> None:
        """Straight up to the capture pose, re-planned from where the arm is now (a released drug may have
        nudged it off the planned place pose)."""
        q = self.robot.state().q
        traj = plan.retreat
        if np.abs(q - plan.waypoints["retreat"][0]).max() > 1e-3:
            try:
                T_now = self.motion.kin.forward(q)
                wp = self.motion._line(T_now, plan.poses_base["retreat"], q)
                traj, _ = self.motion.plan(wp, "retreat")
            except (IKError, PlanningError) as err:
                rec.event(f"retreat re-plan failed: {err}")
                self._recover(rec)
                return
        if not self._run(a, rec, "retreat", traj):
            self._recover(rec)

    def _return_to_tray(self, a, rec) -> None:
        """Carry a wrong drug back over the tray and let it go there (never into the box)."""
        T = self.motion.kin.forward(self.robot.state().q)
        drop = T.copy()
        drop[:3, 3] = (
            self.motion.T_base_world[:3, :3] @ np.array([0.0, 0.0, 0.12]) + self.motion.T_base_world[:3, 3]
        )
        try:
            traj, _ = self.motion.move_to(self.robot.state().q, drop, "return_to_tray")
            if self._run(a, rec, "return_to_tray", traj):
                self.robot.open_gripper(None)
                self._hold(self.settle_s)
        except (IKError, PlanningError) as err:
            rec.event(f"return to tray failed: {err}")
        a.cause = "wrong_class"
        self._recover(rec)

    # -- one episode --------------------------------------------------------------------------------
    def run(self, seed: int, order_text: str | None = None, classes=None) -> EpisodeResult:
        from .recording import EpisodeRecorder

        t_wall = time.perf_counter()
        self.cell.reset(seed, n_drugs=self.n_drugs, classes=classes)
        # the cell may build a new robot / camera per pile (SimCell does): the pipeline drives those
        self.robot = self.pipe.robot = self.cell.robot
        self.pipe.camera = self.cell.camera
        self.home = np.asarray(self.robot.state().q, dtype=float)
        self.classes = {k: pl.spec.short for k, pl in enumerate(self.cell.placements, start=1)}
        if self.motion.packer is not None:
            self.motion.packer.reset()  # an empty box for every pile
        present = set(self.cell.objects_in_tray())
        order = Order.parse(order_text, sorted(set(s for s in self.pipe.selector.specs)))
        rec = self.recorder_factory(seed) if self.recorder_factory else EpisodeRecorder(None)
        rec.event(
            f"episode seed {seed}: {len(present)} drugs {sorted(self.classes.values())}"
            + (f", order {order_text}" if order else "")
        )
        sim0 = self.cell.sim_time_s
        attempts: list[Attempt] = []
        consecutive, empty_looks, blocked, end, loop_errors = 0, 0, set(), "", 0
        failed_grasps: list = []  # Grasp3D of the grasps that missed or slipped since the last success
        push_tries: dict = {}  # push.push_key -> pushes
        while True:
            if not set(self.cell.objects_in_tray()):
                end = "tray_empty"
                break
            if order is not None and order.done:
                end = "order_filled"
                break
            n_grasps = sum(a.kind == "grasp" for a in attempts)
            if n_grasps >= self.max_attempts:
                end = "max_attempts"
                break
            a = Attempt(seed, len(attempts), sim_start_s=self.cell.sim_time_s - sim0)
            t0, s0 = time.perf_counter(), self.cell.sim_time_s
            fired0 = dict(self.faults.fired) if self.faults is not None else {}
            nothing = None
            try:
                self._attempt(a, rec, blocked, order, failed_grasps)
            except NothingFound as err:
                nothing = err
                a.kind = "perception"
                msg = str(err)
                fired = self._fired_since(fired0)
                a.cause = (
                    "model_returned_nothing"
                    if "model_empty" in fired
                    else "bad_depth"
                    if "depth" in msg
                    else "no_grasp"
                    if "graspable" in msg
                    else "no_instance"
                )
                a.detail = msg
            except GraspPoseError as err:
                a.cause, a.detail = "bad_depth", str(err)
            except IKError as err:
                a.cause, a.detail = "ik_failure", str(err)
            except PlanningError as err:
                a.cause, a.detail = "plan_infeasible", str(err)
            except Exception as err:  # noqa: BLE001 -- the loop never crashes: record and end the episode
                a.cause, a.detail = f"error: {type(err).__name__}: {err}", traceback.format_exc(limit=8)
                loop_errors += 1
            a.faults = self._fired_since(fired0)
            a.sim_time_s = self.cell.sim_time_s - s0
            a.wall_s = time.perf_counter() - t0
            attempts.append(a)
            self.log({"type": "attempt", **asdict(a)})
            rec.event(f"attempt {a.index}: {'success' if a.success else a.cause} {a.detail[:200]}")
            if a.cause.startswith("error"):
                end = "error"
                break
            if a.kind == "perception":
                if a.cause == "no_grasp" and push_attempt(self, seed, attempts, rec, nothing, push_tries, sim0):
                    empty_looks = 0  # the scene changed: look again
                    blocked.discard(attempts[-1].target_group)
                    continue
                empty_looks += 1
                if empty_looks > self.perceive_retries:
                    end = "nothing_graspable" if order is None else "order_unfillable"
                    break
                continue
            empty_looks = 0
            if a.success:
                consecutive, blocked, failed_grasps = 0, set(), []
                continue
            if a.cause in ("grasp_missed", "slip_drop") and self.last_grasp3d is not None:
                failed_grasps.append(self.last_grasp3d)
            if a.cause in ("ik_failure", "plan_infeasible", "no_grasp") and a.target_group is not None:
                blocked.add(a.target_group)
            consecutive += 1
            if consecutive >= self.max_failures:
                end = "two_failures"
                break
        in_box = set(self.cell.objects_in_box())
        per_class: dict[str, list[int]] = {}
        for a in attempts:
            if a.kind == "grasp":
                c = a.held_class or a.target_class or "?"
                per_class.setdefault(c, [0, 0])
                per_class[c][0] += int(a.success)
                per_class[c][1] += 1
        causes: dict[str, int] = {}
        for a in attempts:
            if a.cause:
                causes[classify(a.cause)] = causes.get(classify(a.cause), 0) + 1
        wrong = sum(1 for g in in_box if order is not None and self.classes.get(g) not in order.requested)
        result = EpisodeResult(
            seed=seed,
            n_objects=len(present),
            classes=sorted(self.classes.values()),
            attempts=sum(a.kind == "grasp" for a in attempts),
            successes=sum(a.success for a in attempts if a.kind == "grasp"),  # pushes are not grasps
            removed=len(in_box & present),
            wrong_in_box=wrong,
            end=end,
            sim_time_s=self.cell.sim_time_s - sim0,
            wall_s=time.perf_counter() - t_wall,
            order=order.requested if order else None,
            unfilled=order.unfilled() if order else None,
            per_class=per_class,
            causes=causes,
            loop_errors=loop_errors,
            pushes=sum(a.kind == "push" for a in attempts),
            pushes_moved=sum(a.kind == "push" and a.success for a in attempts),
            left=self._left_in_tray(),
            lost=self._lost(present, in_box, attempts),
            rrd=rec.path,
        )
        rec.event(
            f"episode end: {end}; {result.successes}/{result.attempts} grasps, {result.removed}/"
            f"{result.n_objects} removed" + (f"; {order.describe()}" if order else "")
        )
        rec.close()
        return result

    def _lost(self, present: set, in_box: set, attempts) -> list:
        """The pile's drugs now neither in the tray nor in the box nor held: on the table or the floor."""
        placed = {a.held_group for a in attempts if a.kind == "grasp" and a.success}
        gone = present - in_box - set(self.cell.objects_in_tray()) - {self.cell.held_object()}
        pos = self.cell.drug_positions()
        return [[self.classes.get(k), *np.round(pos[k - 1], 3).tolist(), k in placed] for k in sorted(gone)]

    def _left_in_tray(self) -> list:
        size = self.pipe.tray_size_m
        pos = self.cell.drug_positions()
        out = []
        for k in self.cell.objects_in_tray():
            p = pos[k - 1]
            wall = float(min(size[0] / 2 - abs(p[0]), size[1] / 2 - abs(p[1]))) if size is not None else None
            out.append([self.classes.get(k), None if wall is None else round(wall, 4)])
        return out

    def _fired_since(self, before: dict) -> list:
        """The faults injected since the ``before`` snapshot of ``faults.fired``."""
        if self.faults is None:
            return []
        return sorted(k for k, n in self.faults.fired.items() if n > before.get(k, 0))
