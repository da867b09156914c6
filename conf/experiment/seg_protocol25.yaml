# @package _global_
# Issue 13's benchmark protocol: 25 minutes of training at 1 torch thread on a fresh 1500-scene set
# (1050 / 300 / 150), data loading included, validation every epoch on a fixed subset, then the full val split
# and the 150 test scenes with the best checkpoint.
#   python -m sim_datagen out=data/synth/p1500 n_scenes=1500 seed=1500     # fresh scenes (v2 used seed 0)
#   python -m training model=yolo_easb experiment=seg_protocol25 model.net.head=anchor        # paper's head
#   python -m training model=yolo_easb experiment=seg_protocol25 model.net.head=anchor_free   # decoupled head
# The peer it is measured against: ultralytics YOLOv8n-seg from scratch, imgsz 320, batch 8, 1 thread, 25 min.
defaults:
  - seg_cpu
  - _self_

torch_threads: 1
data:
  root: ${paths.data_dir}/synth/p1500
  val_subset: 100          # ~8 s a validation at 1 thread, so every epoch is validated and best-checkpointed
trainer:
  max_epochs: 100          # the time budget ends the run
  max_time: "00:00:25:00"
  min_epochs: 0            # the timer may stop the run in any epoch
  check_val_every_n_epoch: 1
