# Multi-GPU data-parallel training (Lightning DDP): one process per GPU, gradients all-reduced, BatchNorm
# statistics synchronised; validation and test metrics are gathered from every rank, so they are those of the
# whole split, and a wall-clock schedule (trainer.max_time) follows rank 0's clock (training.distributed).
# data.batch_size is per GPU: the effective batch is devices x batch_size.
#   python -m training model=yolo_easb experiment=seg_full trainer=ddp trainer.devices=4
#   python -m training model=iaffga trainer=ddp trainer.devices=2
# On CPU (a check of the set-up, not a speed-up): trainer=ddp trainer.accelerator=cpu trainer.devices=2
#   trainer.precision=32-true
defaults:
  - gpu
strategy: ddp
devices: -1
sync_batchnorm: true
