# @package _global_
# CPU recipe for both SR models with the same budget: 20 minutes of wall clock on ONE torch thread (the cosine LR
# follows the time budget), capped at 5000 Adam steps of 16 LR 48x48 patches; < 30 min including validation/test.
#   python -m training model=srcnn experiment=sr_cpu   /   python -m training model=srcnn_original experiment=sr_cpu
torch_threads: 1
model:
  time_budget_min: 20
trainer:
  accelerator: cpu
  max_steps: 5000
  max_epochs: 1000
  max_time: "00:00:21:00"        # hard cap, so the recipe stays under 30 minutes on a loaded machine
  check_val_every_n_epoch: null
  val_check_interval: 250        # validate every 250 steps (across epochs)
  log_every_n_steps: 25
data:
  batch_size: 16
  patches_per_image: 32
  max_val_images: 30
callbacks:
  early_stopping:
    patience: 100
