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
  aug:                     # fixed-camera augmentation: vary what the cell varies, not more (issue 13)
    scale: 0.25            # YOLOv5 0.5: a +-50 % zoom erases the size cue between the 25 / 30 mm cylinders
                           # (measured 0.1: test 0.928 / full val 0.926 against 0.925 / 0.932 here, a tie)
    hsv_s: 0.4             # YOLOv5 0.7
    hsv_v: 0.2             # YOLOv5 0.4: a -40 % value shift turns Vitamin E's orange into Niuhuang's brown;
                           # the generator's own exposure range is 0.75-1.0
trainer:
  max_epochs: 100          # the time budget ends the run
  max_time: "00:00:45:00"
  min_epochs: 0
  check_val_every_n_epoch: 1
