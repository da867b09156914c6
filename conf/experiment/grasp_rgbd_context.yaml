# @package _global_
# The CPU grasp recipe with the target in context AND the depth channel (ours, not the paper's):
#   python -m training model=iaffga experiment=grasp_rgbd_context
# experiment=grasp_context keeps the neighbours' pixels around the target but tied the masked crop (88.09 % vs
# 87.83 %): in RGB alone a neighbour that blocks a finger looks like one beside the target. Depth (relative to the
# median of the crop's kept pixels, the target and its context, clipped to +-0.1 m: datasets/grasp_crop.py
# network_input) says how far above the target's top it stands, which is what decides `collision_free` and
# `on_top` in the labels.
# Measured at the full 70-min budget (3694 steps): test rectangle metric 77.35 % (masked crop 87.83 %). It is
# worse, and learns slower (val 0.578 at step 1800, masked 0.910). Yet its blocked-finger / under-a-neighbour
# errors fall from 123 to 86 while its errors matching no labelled grasp rise from 20 to 181 (README "Grasp
# detection"). Not a default; untested beyond the CPU budget.
defaults:
  - grasp_context
  - _self_

data:
  depth: true
