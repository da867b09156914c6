"""Fault injection for the pick-and-place loop (``faults.*`` in ``conf/faults/*.yaml``).

Each fault fires independently at its rate on every chance it gets, from its own seeded stream, so a run is
reproducible. What a fault does is real, not a faked outcome -- the loop has to detect and survive it:

- ``ik``: the IK of the grasp pose is treated as failed (``IKError``) -- as when the pose is out of reach;
- ``plan``: the planner's trajectory is treated as infeasible (``PlanningError``);
- ``slip``: the gripper opens during the lift, so the drug really drops back into the tray;
- ``depth``: the captured depth image is emptied (all NaN), as a D435 returning no depth;
- ``model_empty``: the perception returns no instance at all (a model returning nothing);
- ``collision``: the grasp target is lowered ``collision_depth_m`` into the tray floor, so the fingers really
  hit the tray and the simulator's contact check stops the arm.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from datasets.errors import ConfigError

FAULTS = ("ik", "plan", "slip", "depth", "model_empty", "collision")


@dataclass
class FaultInjector:
    rates: dict[str, float] = field(default_factory=dict)
    seed: int = 0
    collision_depth_m: float = 0.03
    fired: dict[str, int] = field(default_factory=dict)

    def __post_init__(self):
        bad = sorted(set(self.rates) - set(FAULTS))
        if bad:
            raise ConfigError(f"faults: unknown fault(s) {bad}; known: {list(FAULTS)}")
        for name, rate in self.rates.items():
            if not 0.0 <= float(rate) <= 1.0:
                raise ConfigError(f"faults.{name}: rate {rate} must be in [0, 1]")
        self.rng = np.random.default_rng([int(self.seed), 7919])

    @classmethod
    def from_config(cls, cfg: Mapping | None, seed: int = 0) -> FaultInjector:
        cfg = dict(cfg or {})
        extra = {"collision_depth_m": float(cfg.pop("collision_depth_m", 0.03))}
        cfg.pop("name", None)
        return cls({k: float(v) for k, v in cfg.items()}, seed=seed, **extra)

    def fire(self, name: str) -> bool:
        """True when fault ``name`` strikes now (draws once per call)."""
        if name not in FAULTS:
            raise ValueError(f"unknown fault {name!r}")
        rate = float(self.rates.get(name, 0.0))
        if rate <= 0.0:
            return False
        hit = bool(self.rng.random() < rate)
        if hit:
            self.fired[name] = self.fired.get(name, 0) + 1
        return hit

    @property
    def active(self) -> bool:
        return any(float(r) > 0 for r in self.rates.values())
