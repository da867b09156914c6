# SR on the target crop (160x160 low-res -> the grasp net's 320x320) instead of the whole frame.
defaults:
  - paper
  - _self_
stages:
  sr:
    where: crop
