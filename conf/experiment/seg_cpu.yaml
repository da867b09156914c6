# @package _global_
# CPU recipe (<= 90 min on 2 cores): n scale, imgsz 320.  python -m training model=yolo_easb experiment=seg_cpu
# Ends at max_epochs or max_time, whichever comes first; the cosine lr follows whichever is further along
# (SegmentationModule.progress), so a run slowed by a busy machine still anneals to lrf before it stops.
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
  optim:
    nbs: 16                # nominal batch 16 (accumulate 2) instead of 64: 4x more SGD steps in the CPU budget;
                           # at 64 a 70-min run makes only ~300 optimizer steps (measured: mask mAP50 0.0 after
                           # 3 epochs / 48 steps). Weight decay is rescaled by YOLOv5's bs*accumulate/nbs rule.
  val:
    max_det: 100           # COCO's own maxDets; keeps per-epoch validation cheap on 2 cores (YOLOv5 uses 300)
trainer:
  max_epochs: 120          # ~12 img/s x 80 min / 420 train scenes on an idle 2-core machine
  max_time: "00:01:20:00"  # + decoding and the final test pass: <= 90 min
  check_val_every_n_epoch: 3
  log_every_n_steps: 10
