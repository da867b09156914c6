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
synthetic_target_db: 3.0    # with natural.enabled: the improved model must keep this gain on the synthetic split
natural:                    # does the model hurt another camera? natural photos vs bicubic (evaluation/reports/sr_natural.py)
  enabled: false            #   python -m evaluation report=super_resolution checkpoint=weights/srcnn.onnx report.natural.enabled=true
  images: [astronaut, chelsea, coffee, rocket, camera, brick, grass, motorcycle]   # skimage.data sample photos
  folder: null              # or every image under this folder (your own photos)
  degradations:
    generator: {blur_sigma: [0.5, 1.2], noise_sigma: [1.0, 4.0]}   # the generator's own (conf/datagen.yaml lowres)
    clean: {blur_sigma: 0.0, noise_sigma: 0.0}                       # a clean x2 area downscale
