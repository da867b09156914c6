"""The records of the pick-and-place loop (``inference.episode``): one ``Attempt`` per grasp, perception or push
(a JSON line each in ``attempts.jsonl``) and one ``EpisodeResult`` per episode (``episodes.jsonl``)."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class Attempt:
    episode_seed: int
    index: int
    kind: str = "grasp"  # "grasp" (a target was chosen), "perception" (nothing to try) or "push" (inference.push)
    executed: bool = False  # the arm moved towards the drug
    success: bool = False
    cause: str = ""  # "" on success
    detail: str = ""
    target_class: str | None = None
    target_group: int | None = None
    grasp_source: str | None = None  # "net" | "depth_top" | "wall_turn" (Target.source)
    held_group: int | None = None
    held_class: str | None = None
    lift_m: float | None = None
    jaw_gap_m: float | None = None  # the gap between the pads once closed on the drug
    perceived_class: str | None = None  # set when the jaw gap re-named the target (target_class is the new name)
    sim_time_s: float = 0.0  # simulated time this attempt took
    sim_start_s: float = 0.0
    wall_s: float = 0.0
    timings_ms: dict = field(default_factory=dict)
    plan: dict = field(default_factory=dict)  # per trajectory: duration, planning wall s, waypoints
    faults: list = field(default_factory=list)
    truth: dict = field(default_factory=dict)  # the simulator's view of the grasp as the jaws close (SimCell.grasp_truth)


@dataclass
class EpisodeResult:
    seed: int
    n_objects: int
    classes: list
    attempts: int  # grasp attempts (a target chosen)
    successes: int
    removed: int  # objects that ended in the box
    wrong_in_box: int  # drugs in the box that were not wanted (must stay 0)
    end: str
    sim_time_s: float
    wall_s: float
    order: dict | None = None
    unfilled: dict | None = None
    per_class: dict = field(default_factory=dict)  # class -> [successes, attempts]
    causes: dict = field(default_factory=dict)  # failure cause -> count
    loop_errors: int = 0
    pushes: int = 0  # push attempts (inference.push)
    pushes_moved: int = 0  # ... that moved the drug
    left: list = field(default_factory=list)  # drugs left in the tray: [class, distance of its centre to a wall (m)]
    # drugs of the pile that ended outside both the tray and the box (on the table): [class, x, y, z (world m),
    # whether it had been placed in the box by a successful grasp (and was knocked or slid out later)]
    lost: list = field(default_factory=list)
    rrd: str | None = None

    @property
    def success_rate(self) -> float:
        return self.successes / self.attempts if self.attempts else float("nan")

    @property
    def declutter_rate(self) -> float:
        return self.removed / self.n_objects if self.n_objects else float("nan")


def classify(cause: str) -> str:
    return cause.split(":")[0]


__all__ = ["Attempt", "EpisodeResult", "classify"]
