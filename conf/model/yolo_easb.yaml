# @package _global_
# YOLO-EASB (paper: YOLOv5-seg + E-A-SPPFCSPC + BiFPNC):  python -m training model=yolo_easb
# Every part is switchable:  model.net.spp=sppf|sppfcspc|e_a_sppfcspc   model.net.neck=fpn_pan|bifpnc
#   model.net.head=anchor|anchor_free  (YOLOv5's anchor head, the paper's; or the YOLOv8-style decoupled head)
# The paper's 4-row ablation as one multirun:
#   python -m training -m model=yolo_easb model.net.spp=sppf,e_a_sppfcspc model.net.neck=fpn_pan,bifpnc
defaults:
  - override /data: synth_seg

model:
  _target_: training.segmentation.SegmentationModule
  net:
    scale: n               # n (depth 0.33, width 0.25) | s (0.33, 0.50); or set depth_multiple/width_multiple
    spp: e_a_sppfcspc      # sppf (YOLOv5) | sppfcspc | e_a_sppfcspc (SPPFCSPC + ECA + ADaFF, paper)
    neck: bifpnc           # fpn_pan (YOLOv5) | bifpnc (paper Eq. 3-7)
    nm: 32                 # mask coefficients / prototypes
    eca_gamma: 1.5         # paper Eq. 1
    eca_b: 1.0             # paper Eq. 1
    bifpn_eps: 1.0e-4      # paper Eq. 3
    head: anchor_free      # anchor (YOLOv5-seg, paper Tables 1-2) | anchor_free (decoupled, DFL, TAL; YOLOv8-seg).
                           # The default by measurement (issue 13 protocol, 25 min at 1 thread on p1500): test mask
                           # mAP50 0.726 anchor_free vs 0.556 anchor. report=seg_ablation pins anchor (the paper's).
    reg_max: 16            # anchor_free: DFL bins per box side
  loss:                    # anchor head: YOLOv5-seg hyp.scratch-low
    box: 0.05
    cls: 0.5
    obj: 1.0
    anchor_t: 4.0
    balance: [4.0, 1.0, 0.4]
    label_smoothing: 0.0
  loss_af:                 # anchor_free head: YOLOv8 gains and task-aligned assigner
    box: 7.5               # CIoU (the mask loss uses this gain too)
    cls: 0.5               # BCE against the task-aligned soft targets
    dfl: 1.5               # distribution focal loss
    topk: 10               # cells per object
    alpha: 0.5             # t = s^alpha * u^beta
    beta: 6.0
  optim:
    name: sgd              # sgd (YOLOv5) | adamw (ultralytics' choice for short runs; see experiment=seg_cpu)
    lr0: 0.01
    lrf: 0.01
    momentum: 0.937
    nesterov: true
    weight_decay: 5.0e-4
    warmup_epochs: 3.0
    warmup_min_iters: 100
    warmup_momentum: 0.8
    warmup_bias_lr: 0.1
    schedule: cosine       # cosine | linear
    nbs: 64                # nominal batch, reached by gradient accumulation
    grad_clip: 10.0
  ema:
    decay: 0.9999
    tau: 2000
  val:
    conf: 0.001            # YOLOv5 validation NMS
    iou: 0.6
    max_det: 300
    pr_conf: 0.25          # precision / recall at this confidence
    plot_conf: 0.25        # sample predictions drawn to rerun
  classes: ${data.classes}
  imgsz: ${data.imgsz}
  export_size: null        # ONNX input (H, W); null = the square imgsz letterbox training tested at
  export_name: yolo_easb
  log_samples: 4
  monitor: val/mask_map50
  monitor_mode: max
  compile: false           # torch.compile the training forward (inductor): +12% img/s on 2 CPU cores after ~60 s
  channels_last: false     # NHWC weights/inputs for oneDNN: +5% img/s on CPU
