# @package _global_
# CPU recipe for both SR models, the same budget for each (5000 Adam steps of 16 LR 48x48 patches), < 30 min on
# one core:  python -m training model=srcnn experiment=sr_cpu   /   model=srcnn_original experiment=sr_cpu
torch_threads: 1
trainer:
  accelerator: cpu
  max_steps: 5000
  max_epochs: 1000
  max_time: "00:00:28:00"        # hard cap so the recipe stays under 30 minutes even on a loaded machine
  check_val_every_n_epoch: null
  val_check_interval: 500        # validate every 500 steps (across epochs)
  log_every_n_steps: 50
data:
  batch_size: 16
  patches_per_image: 32
  max_val_images: 60
callbacks:
  early_stopping:
    patience: 100
