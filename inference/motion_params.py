"""``pipeline.motion`` in config: the heights, leads and timing options of the pick motions (``inference.motion``)."""

from __future__ import annotations

from dataclasses import dataclass

from .box_packing import SLOT_ORDERS


@dataclass
class MotionParams:
    """``pipeline.motion`` in config (metres)."""

    approach_m: float = 0.08  # pre-grasp height above the grasp
    tip_clearance_m: float = (
        0.011  # lowest TCP height above the tray floor (finger tips 10 mm beyond the TCP)
    )
    lift_m: float = 0.10  # lift-off above the grasp
    set_down_m: float = 0.06  # set-down above the place pose
    place_clearance_m: float = 0.015  # drug bottom above the box floor at the release (drop-in)
    rim_clearance_m: float = 0.03  # drug bottom above the tray wall / box rim at lift-off / set-down
    retreat_m: float = 0.08  # straight up after the release (the capture pose)
    slot_pitch_m: float = 0.06  # spacing of the release points in the box
    slot_order: str = "corners"  # the order the release points are used in (``SLOT_ORDERS``)
    via_height_m: float = 0.20  # lowest TCP height of the approach's via point above the tray floor
    # > 0: the approach's first via point is this far straight above the start (rising out of the box like the
    # transfer's lift-off), so the quintic carries the move across; 0: the midpoint at ``via_height_m``
    approach_rise_m: float = 0.0
    # Leads: each knot next to a rest point also moves this far (world x-y) toward the other end of the move, so
    # that the base joint is already turning at the knot. With a vertical knot the base starts the quintic at
    # rest (h1 = θ0 + c τ³ has zero velocity where θ1 = θ0), the other joints do not, and the quintic bulges
    # upward: the TCP path of a transfer was 1.6x its chord. 0 = the vertical knots.
    lift_lead_m: float = 0.0  # the transfer's lift-off, toward the box
    set_down_lead_m: float = 0.0  # the transfer's set-down, back toward the tray
    approach_rise_lead_m: float = 0.0  # the approach's rise out of the box (``approach_rise_m`` > 0), toward the tray
    # with leads the transfer flies lower: a plan counts only if its TCP rises at least this far above the grasp
    # (the loop judges a lift of 5 cm)
    min_rise_m: float = 0.06
    # not in the paper: fly each planned 3-5-3 path along its time-optimal time law (``planner.retime``,
    # TOPP-RA on a grid, certified limits); False = the 3-5-3's own timing (the paper's)
    time_optimal: bool = False
    # with time_optimal: the TCP speed cap (m/s) on the first and last segment of each motion whose end is over
    # the tray or the box (``among_drugs``: lift-off, descent, set-down into the box; not the push's park pose
    # beside the tray); 0 = the full cap throughout
    end_speed_m_s: float = 0.0
    # not in the paper, with time_optimal: the TCP cap on the first segment of an approach that starts in the box
    # (the rise out of it after a release: the jaws open, nothing held, the drug below); 0 = end_speed_m_s
    box_exit_speed_m_s: float = 0.0
    # not in the paper, with time_optimal: the same for the straight rise at the start of the push's way back
    # (``push_back``: the closed fingers beside the pushed drug) and of a recovery (the jaws opened, nothing held);
    # 0 = end_speed_m_s
    empty_rise_speed_m_s: float = 0.0
    # not in the paper, with time_optimal: the TCP cap on the transfer's first segment, the lift-off with the drug
    # in the jaws, where a grasp can slip; 0 = end_speed_m_s (the descent and the set-down keep end_speed_m_s)
    lift_off_speed_m_s: float = 0.0
    # > 0: the set-down into the box is a guarded move: where the TCP lags its reference by this much (the fingers
    # or the drug met the drugs already in the box) the arm stops and releases there; 0 = the tracking fault
    set_down_guard_m: float = 0.0
    # > 1, with time_optimal: also try each motion's 3-5-3 path with its end segment times scaled by this (a
    # flatter path through the same waypoints; ``MotionPlanner.plan``), taken where it is faster and clears the
    # rims and the pile seen in the depth (``fingers_clear``, ``grasp_pose.pile_top_z``); 1 = the planner's own
    # path only
    shape_end_ratio: float = 1.0
    # not in the paper: also try the transfer with one knot low and the other conservative (the lift-off low and
    # the set-down over the box's recorded pile, or the reverse), not only both low or both high
    mixed_heights: bool = False

    @classmethod
    def from_config(cls, cfg) -> MotionParams:
        cfg = dict(cfg or {})
        from datasets.errors import ConfigError

        bad = sorted(set(cfg) - set(cls.__dataclass_fields__))
        if bad:
            raise ConfigError(
                f"pipeline.motion: unknown key(s) {bad}; known: {sorted(cls.__dataclass_fields__)}"
            )
        kinds = {k: type(f.default) if isinstance(f.default, (bool, str)) else float
                 for k, f in cls.__dataclass_fields__.items()}  # fmt: skip
        for k, v in cfg.items():
            if kinds[k] is bool and not isinstance(v, bool):
                raise ConfigError(f"pipeline.motion.{k}: expected true or false, got {v!r}")
        order = cfg.get("slot_order", cls.slot_order)
        if order not in SLOT_ORDERS:
            raise ConfigError(f"pipeline.motion.slot_order: {order!r}; known: {sorted(SLOT_ORDERS)}")
        return cls(**{k: kinds[k](v) for k, v in cfg.items()})
