"""Time-optimal 3-5-3 joint trajectories (paper, "Framework for robotic arm trajectory planning").

``Planner.from_config(cfg).plan(waypoints) -> Trajectory``: the segment times of a cubic-quintic-cubic
trajectory through start, lift-off, set-down and goal are optimised by the improved PSO (``ipso``), a
standard PSO (``pso``) or the exact closed-form-scale + ratio search (``exact``) under exact joint
velocity / acceleration / position limits and an optional TCP speed cap.
"""

from .constraints import BatchEvaluator, Feasibility, TcpSpeed, check
from .limits import Limits
from .retime import Retimed, check_retimed, retime_checked
from .trajectory353 import Trajectory

__all__ = [
    "BatchEvaluator",
    "Feasibility",
    "Limits",
    "Retimed",
    "TcpSpeed",
    "Trajectory",
    "check",
    "check_retimed",
    "retime_checked",
]
