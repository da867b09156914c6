# @package _global_
# CPU recipe (<= 90 min on 2 cores): n scale, imgsz 320.  python -m training model=yolo_easb experiment=seg_cpu
# Ends at max_epochs or max_time, whichever comes first; the cosine lr follows whichever is further along
# (SegmentationModule.progress), so a run slowed by a busy machine still anneals to lrf before it stops.
defaults:
  - override /trainer: cpu

torch_threads: 2
data:
  root: ${paths.data_dir}/synth/v2   # 3000 scenes (2100/600/300): python -m sim_datagen out=data/synth/v2 n_scenes=3000
  imgsz: 320
  batch_size: 8
  num_workers: 1
model:
  net:
    scale: n
  optim:
    # Short-budget optimiser, as ultralytics' optimizer=auto chooses below 10k iterations: AdamW with
    # lr 0.002*5/(4+nc) = 7.14e-4, beta1 0.9. With YOLOv5's SGD (lr 0.01, nbs 64) a CPU run makes only ~300
    # optimizer steps; measured here: class loss still at its prior (BCE 0.33/level) and mask mAP50 0.0 after
    # 5 epochs. Nominal batch 16 (accumulate 2) gives 4x more steps; weight decay follows bs*accumulate/nbs.
    name: adamw
    lr0: 7.14e-4
    momentum: 0.9
    nbs: 16
    warmup_epochs: 1.0     # 262 iterations of 2100 scenes (YOLOv5's 3 epochs were sized for 600 scenes)
    warmup_bias_lr: 0.0    # ultralytics sets 0 with AdamW: an Adam step is ~lr in size, so a 0.1 bias lr moves
                           # every bias by ~0.1 a step in the first iterations (YOLOv5's 0.1 was sized for SGD)
  compile: true            # measured 12.1 -> 14.2 img/s (YOLO-EASB-n, with channels_last)
  channels_last: true
  val:
    max_det: 100           # COCO's own maxDets; keeps per-epoch validation cheap on 2 cores (YOLOv5 uses 300)
trainer:
  max_epochs: 30           # ~14 img/s x 80 min / 2100 train scenes on an idle 2-core machine
  max_time: "00:01:20:00"  # + decoding and the final test pass: <= 90 min
  check_val_every_n_epoch: 3
  log_every_n_steps: 10
