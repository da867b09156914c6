# Shared joint limits of the UR5 (CB3), REFERENCE.md; radians, seconds.
n_joints: 6
velocity: 3.141592653589793        # 180°/s on every joint
acceleration: 3.141592653589793    # π rad/s² (UR publishes none; MoveIt's UR value)
position_min: -6.283185307179586   # ±360°
position_max: 6.283185307179586
tcp_speed:
  enabled: false   # the lab-safe TCP cap, checked through forward kinematics along the path
  cap: 0.25        # m/s (250 mm/s)
  search_samples: 16   # per segment inside the optimiser (the TCP speed is not a polynomial)
  check_samples: 2000  # per segment in the final check
