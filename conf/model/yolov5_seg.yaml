# @package _global_
# YOLOv5-seg baseline (SPPF + FPN/PAN), the first row of the paper's ablation:  python -m training model=yolov5_seg
defaults:
  - yolo_easb
  - _self_

model:
  net:
    spp: sppf
    neck: fpn_pan
    head: anchor           # YOLOv5-seg's own anchor head (the project default, yolo_easb, is anchor_free)
  export_name: yolov5_seg
