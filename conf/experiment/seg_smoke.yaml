# @package _global_
# Seconds-long end-to-end check (tests, CI): tiny images, 2 epochs.  ... experiment=seg_smoke data.root=...
defaults:
  - override /trainer: cpu

torch_threads: 1          # tests share the machine
test: false
data:
  imgsz: 160
  batch_size: 2
  num_workers: 0
  aug:
    mosaic: 0.0
model:
  log_samples: 2
trainer:
  max_epochs: 2
  log_every_n_steps: 1
