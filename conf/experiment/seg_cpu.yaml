# @package _global_
# CPU recipe (<= 90 min on 2 cores): n scale, imgsz 320.  python -m training model=yolo_easb experiment=seg_cpu
defaults:
  - override /trainer: cpu

torch_threads: 2
data:
  imgsz: 320
  batch_size: 8
  num_workers: 1
model:
  net:
    scale: n
trainer:
  max_epochs: 60
  check_val_every_n_epoch: 5
  log_every_n_steps: 10
callbacks:
  early_stopping:
    patience: 100
