# python -m evaluation report=segmentation checkpoint=<best.ckpt | model.onnx | [a.ckpt, b.onnx]>
# Mask mAP50 / mAP50-95 per class (pycocotools), P and R, in the layout of the paper's Tables 1-2.
module: segmentation
models: null              # more models (rows) besides `checkpoint`, e.g. [models/yolov5_seg.onnx]
data_root: ${paths.synth_default.root}   # synthetic scenes or a user's LabelMe folder
auto_generate: ${paths.synth_default}   # missing default data_root -> generated on first use; null: never
split: test
val_fraction: 0.2         # only for a folder without splits/ (seeded shuffle, as datasets.seg_data)
test_fraction: 0.1
split_seed: 0
limit: null               # evaluate the first N images only
classes: null             # null: the model card's classes
imgsz: null               # null: the model card's input_size (rectangular letterbox if the ONNX is dynamic)
conf: 0.001               # YOLOv5 validation NMS: conf 0.001, IoU 0.6, max_det 300
iou: 0.6
max_det: 300
multi_label: false
pr_conf: 0.25             # precision/recall at this confidence (the prediction threshold), or best_f1
threads: 2                # onnxruntime intra-op threads
overlays: 4               # ground truth | prediction PNG of the first N images
