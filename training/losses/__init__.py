"""Training losses."""

from training.losses.yolo_seg_loss import YoloSegLoss, bbox_ciou

__all__ = ["YoloSegLoss", "bbox_ciou"]
