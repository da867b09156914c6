# python -m evaluation report=super_resolution checkpoint=models/srcnn.onnx report.original=models/srcnn_original.onnx
# Models may be .onnx (card beside it) or .ckpt (exported into the report folder first).
module: super_resolution
improved: null              # the improved SRCNN; `checkpoint=` is used when this is null
original: null              # the original SRCNN baseline (optional)
segmenter: null             # optional: models/yolo_easb.onnx -> downstream mask mAP50, bicubic vs SR input
data_root: ${paths.synth_default.root}
auto_generate: ${paths.synth_default}   # missing default data_root -> generated on first use; null: never
source: pairs               # pairs (synthetic scenes) | folder (any images, degraded like the generator)
split: test
max_images: null
threads: 2                  # onnxruntime intra-op threads
runtime_lr_size: [320, 240] # LR frame (w, h) timed -> k x
runtime_repeats: 30
figure_images: 3            # rows of the crop figure
crop_size: 96               # HR crop side in the figure
