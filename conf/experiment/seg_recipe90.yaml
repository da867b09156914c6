# @package _global_
# Issue 13's 90-minute CPU recipe at 2 threads on data/synth/v2 (targets: test mask mAP50 >= 0.95, no class
# below 0.85 AP50).   python -m training model=yolo_easb experiment=seg_recipe90 [model.net.head=anchor_free]
defaults:
  - seg_recipe45
  - _self_

trainer:
  max_time: "00:01:30:00"
