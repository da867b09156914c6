# @package _global_
# Issue 13's 45-minute CPU recipe at 2 threads on data/synth/v2 (target: test mask mAP50 >= 0.93).
#   python -m training model=yolo_easb experiment=seg_recipe45 [model.net.head=anchor_free]
# Every epoch is validated on a fixed 150-scene subset of the 600 val scenes (best-checkpointing sees every
# epoch); after the timer the full val split and the 300 test scenes are scored with the best checkpoint.
defaults:
  - seg_cpu
  - _self_

torch_threads: 2
data:
  val_subset: 150
trainer:
  max_epochs: 100          # the time budget ends the run
  max_time: "00:00:45:00"
  min_epochs: 0
  check_val_every_n_epoch: 1
