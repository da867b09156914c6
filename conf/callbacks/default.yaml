# Each model config sets `monitor` / `monitor_mode` (e.g. val/mask_map50, max).
model_checkpoint:
  _target_: training.callbacks.FinalStateCheckpoint   # ModelCheckpoint whose last.ckpt is the final, validated state
  dirpath: ${paths.output_dir}/checkpoints
  filename: "best-{epoch:03d}"
  monitor: ${model.monitor}
  mode: ${model.monitor_mode}
  save_last: true
  last_every_epoch: true     # also a resume point at every epoch end: a killed run loses <= 1 epoch
  save_top_k: 1
  auto_insert_metric_name: false
early_stopping:
  _target_: lightning.pytorch.callbacks.EarlyStopping
  monitor: ${model.monitor}
  mode: ${model.monitor_mode}
  patience: 100
  check_finite: true
  check_on_train_epoch_end: false   # check after validation: a run resumed from a validation-end last.ckpt
                                    # starts by ending that epoch, before any new validation metric exists
lr_monitor:
  _target_: lightning.pytorch.callbacks.LearningRateMonitor
  logging_interval: step
run_summary:
  _target_: training.callbacks.RunSummary
  output_dir: ${paths.output_dir}
  monitor: ${model.monitor}
  mode: ${model.monitor_mode}
close_mosaic:              # no-op for data modules without mosaic (super-resolution)
  _target_: training.callbacks.CloseMosaic
  last_fraction: 0.1       # ultralytics close_mosaic=10 of 100 epochs
