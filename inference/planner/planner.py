"""``Planner``: the time-optimal 3-5-3 planner the executor calls, ``plan(waypoints) -> Trajectory``.

It picks the optimiser from config (``pso``, ``ipso`` or ``exact``), optimises the segment times under
the exact limits, and returns a trajectory that passes the exact check (``constraints.check``): if the
optimiser's best still breaks a velocity / acceleration / TCP limit by rounding or TCP sampling, the
trajectory is scaled by the closed-form factor until it does not.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from datasets.errors import ConfigError

from ..kinematics import UR5
from .constraints import BatchEvaluator, TcpSpeed, check
from .exact import ExactOptimum
from .ipso import ImprovedPSO
from .limits import Limits
from .pso import ParticleSwarm
from .trajectory353 import Trajectory

OPTIMISERS = ("pso", "ipso", "exact")
HOLD_DURATION_S = 1e-3  # a zero-length move: a hold this long (see Planner.hold)
ZERO_MOVE_RAD = 1e-200  # waypoints closer than this on every joint are a zero-length move


class PlanningError(ValueError):
    """No trajectory meets the limits (e.g. the joint-position limits for every ratio, or the TCP cap)."""


def _plain(cfg) -> dict:
    if cfg is None:
        return {}
    try:
        from omegaconf import DictConfig, OmegaConf

        if isinstance(cfg, DictConfig):
            return OmegaConf.to_container(cfg, resolve=True)
    except ImportError:  # pragma: no cover
        pass
    return dict(cfg)


def build_optimiser(name: str, swarm: Mapping | None = None, improved: Mapping | None = None, exact=None):
    if name == "pso":
        return ParticleSwarm(**_plain(swarm))
    if name == "ipso":
        return ImprovedPSO(**_plain(improved), **_plain(swarm))
    if name == "exact":
        return ExactOptimum(**_plain(exact))
    raise ConfigError(f"planner.optimiser: {name!r} is not one of {OPTIMISERS}")


@dataclass
class PlanInfo:
    """What the last ``plan`` call did."""

    optimiser: str
    total_time: float
    optimiser_time: float  # the optimiser's own best before the final check
    final_scale: float  # 1.0 unless the final exact check had to slow the plan down
    wall_s: float
    curve: np.ndarray | None


class Planner:
    """Time-optimal 3-5-3 planning through start, lift-off, set-down and goal (4 × J joint waypoints)."""

    def __init__(
        self,
        optimiser,
        limits: Limits,
        kinematics: UR5 | None = None,
        tcp_search_samples: int = 16,
        tcp_check_samples: int = 2000,
        seed: int | None = 0,
        default_durations=(1.0, 2.0, 1.0),
        max_duration: float = 60.0,
    ):
        self.optimiser = optimiser
        self.limits = limits
        self.kinematics = kinematics
        self.tcp = None
        if limits.tcp_speed is not None:
            if kinematics is None or limits.n_joints != 6:
                raise ConfigError(
                    "limits.tcp_speed: a TCP cap needs the 6-joint UR5 kinematics (kinematics.model: ur5)"
                )
            self.tcp = TcpSpeed(limits.tcp_speed, kinematics.tcp_speed, tcp_search_samples, tcp_check_samples)
        self.rng = np.random.default_rng(seed)
        self.default_durations = np.asarray(default_durations, dtype=float).reshape(3)
        if np.any(self.default_durations <= 0):
            raise ConfigError(f"planner.default_durations must be > 0, got {self.default_durations.tolist()}")
        self.max_duration = float(max_duration)
        self.last: PlanInfo | None = None

    @classmethod
    def from_config(cls, cfg: Mapping) -> Planner:
        """``cfg`` is a ``conf/planner/<name>.yaml`` node (optimiser, swarm / improved / exact, limits, ...)."""
        if "optimiser" not in cfg:
            raise ConfigError("planner.optimiser is missing: one of pso, ipso, exact")
        if "limits" not in cfg:
            raise ConfigError("planner.limits is missing (see conf/planner/limits/ur5.yaml)")
        limits = Limits.from_config(cfg["limits"])
        kin_cfg = cfg.get("kinematics") or {}
        kinematics = None
        if limits.n_joints == 6 and kin_cfg.get("model", "ur5") == "ur5":
            kinematics = UR5.with_tool_offset(kin_cfg.get("tool_offset", [0.0, 0.0, 0.0]))
        tcp_cfg = cfg["limits"].get("tcp_speed") or {}
        optimiser = build_optimiser(
            str(cfg["optimiser"]), cfg.get("swarm"), cfg.get("improved"), cfg.get("exact")
        )
        return cls(
            optimiser,
            limits,
            kinematics,
            tcp_search_samples=int(tcp_cfg.get("search_samples", 16)),
            tcp_check_samples=int(tcp_cfg.get("check_samples", 2000)),
            seed=cfg.get("seed", 0),
            default_durations=cfg.get("default_durations", (1.0, 2.0, 1.0)),
            max_duration=float(cfg.get("max_duration", 60.0)),
        )

    def evaluator(self, waypoints) -> BatchEvaluator:
        return BatchEvaluator(waypoints, self.limits, self.tcp)

    def plan(self, waypoints, rng: np.random.Generator | None = None) -> Trajectory:
        """The shortest trajectory the optimiser finds; always passes the exact check.

        A zero-length move (all four waypoints equal, e.g. a re-plan at the goal) is not an error: it returns
        ``hold(q)``, a trajectory that stays at q with zero velocity and acceleration."""
        evaluator = self.evaluator(waypoints)
        if np.abs(np.diff(evaluator.waypoints, axis=0)).max() <= ZERO_MOVE_RAD:
            return self.hold(evaluator.waypoints)
        try:
            result = self.optimiser.optimise(evaluator, self.rng if rng is None else rng)
        except ConfigError:
            raise
        except ValueError as e:  # the optimisers' "no ratio meets the position limits": infeasible, say why
            raise PlanningError(str(e)) from None
        t = np.asarray(result.durations, dtype=float)
        if not (np.all(np.isfinite(t)) and np.all(t > 0)):
            raise PlanningError(
                f"planner: the {self.optimiser.name} optimiser returned segment times {t.tolist()} for a move of "
                f"at most {np.abs(np.diff(evaluator.waypoints, axis=0)).max():.3g} rad; need finite times > 0"
            )
        trajectory = self.make_feasible(Trajectory.from_durations(result.durations, evaluator.waypoints))
        self.last = PlanInfo(
            optimiser=self.optimiser.name,
            total_time=trajectory.duration,
            optimiser_time=float(result.total_time),
            final_scale=trajectory.duration / float(np.sum(result.durations)),
            wall_s=result.wall_s,
            curve=getattr(result, "curve", None),
        )
        return trajectory

    def hold(self, waypoints) -> Trajectory:
        """A zero-length move: the 3-5-3 through ``waypoints`` (4, J), all equal to within ``ZERO_MOVE_RAD``,
        in ``HOLD_DURATION_S``; zero (or below 1e-190 rad/s) velocity and acceleration. Not 0 s: every segment
        keeps a positive duration, so ``sample``, ``sample_at_rate`` and ``maxima`` stay defined, and an
        executor runs it as a no-op. (The optimisers cannot: with nothing to move every time ratio scores 0.)"""
        q = self.limits.check_waypoints(waypoints)
        trajectory = self.make_feasible(Trajectory.from_durations(np.full(3, HOLD_DURATION_S / 3.0), q))
        self.last = PlanInfo(self.optimiser.name, trajectory.duration, 0.0, 1.0, 0.0, None)
        return trajectory

    def baseline(self, waypoints) -> Trajectory:
        """The un-optimised 3-5-3: ``default_durations``, slowed down (never sped up) until feasible."""
        q = self.limits.check_waypoints(waypoints)
        return self.make_feasible(Trajectory.from_durations(self.default_durations, q), speed_up=False)

    def make_feasible(self, trajectory: Trajectory, speed_up: bool = False) -> Trajectory:
        """Scale ``trajectory`` by the exact check's factor until it meets every limit."""
        for _ in range(4):
            report = check(trajectory, self.limits, self.tcp)
            if any("position" in v for v in report.violations):
                raise PlanningError(
                    f"planner: {report.violations[0]}; scaling time cannot fix a position overshoot"
                )
            if report.ok and not (speed_up and report.scale < 1.0):
                break
            trajectory = trajectory.scaled(report.scale * (1.0 + 1e-12))
        else:
            raise PlanningError(f"planner: could not meet the limits by scaling: {report.violations}")
        if trajectory.duration > self.max_duration:
            what = "the TCP speed cap" if self.tcp is not None else "the joint limits"
            raise PlanningError(
                f"planner: {what} need a {trajectory.duration:.1f} s trajectory, over planner.max_duration = "
                f"{self.max_duration:.1f} s; the TCP cap {self.limits.tcp_speed} m/s is unreachable in practice"
                if self.tcp is not None
                else f"planner: {what} need {trajectory.duration:.1f} s > planner.max_duration {self.max_duration:.1f} s"
            )
        return trajectory


def load_config(name: str = "ipso", overrides=(), config_dir=None):
    """Compose ``conf/planner/<name>.yaml`` (with its limits) -> the planner node; overrides are relative
    to it, e.g. ``["improved.perturbation=false", "limits.tcp_speed.enabled=true"]``."""
    from pathlib import Path

    from hydra import compose, initialize_config_dir

    if name not in OPTIMISERS:
        raise ConfigError(f"planner: {name!r} is not one of {OPTIMISERS}")
    conf = Path(config_dir) if config_dir else Path(__file__).resolve().parents[2] / "conf"
    with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
        cfg = compose(config_name=f"planner/{name}", overrides=[f"planner.{o}" for o in overrides])
    return cfg.planner
