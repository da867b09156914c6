# @package _global_
# The CPU grasp recipe with the target in context (ours, not the paper's):
#   python -m training model=iaffga experiment=grasp_context
# experiment=grasp_cpu's masked crop hides the neighbours that decide whether a grasp is collision-free: of the
# shipped grasp_cpu model's wrong top-1 grasps on 60 test scenes, 14 of 22 matched a labelled grasp that is on top
# but blocked by a neighbour (README "Grasp detection"). Here the crop
# keeps every pixel within context_px of the target's mask box and the target's mask is a 4th input channel.
# Measured at the full 70-min budget (README "Grasp detection"): test rectangle metric 88.09 % (masked 87.83 %),
# physical 84.5 % on 200 targets (masked 84.5 %): a tie, so grasp_cpu's masked crop stays the default.
defaults:
  - grasp_cpu
  - _self_

data:
  context_px: 32           # px around the mask box kept (finger thickness 10 mm + clearance ~ 20 px at 0.6 m, + slack)
