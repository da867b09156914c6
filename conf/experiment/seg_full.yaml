# @package _global_
# GPU recipe: s scale, imgsz 640, 300 epochs.  python -m training model=yolo_easb experiment=seg_full
defaults:
  - override /trainer: gpu

data:
  imgsz: 640
  batch_size: 16
  num_workers: 8
model:
  net:
    scale: s
trainer:
  max_epochs: 300
  check_val_every_n_epoch: 1
