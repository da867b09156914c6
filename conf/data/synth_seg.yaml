# Synthetic scenes: <root>/<scene_id>/{rgb.png, <scene_id>.json (LabelMe)}, <root>/splits/{train,val,test}.txt
_target_: datasets.seg_data.SegDataModule
root: ${paths.synth_default.root}
auto_generate: ${paths.synth_default}   # missing default root -> generated on first use; null: never
classes: null            # null: the catalog's 10 short names (datasets.labelme.DEFAULT_CLASS_NAMES)
imgsz: 640               # square letterbox side, a multiple of 32
batch_size: 16
num_workers: 2
val_fraction: 0.2        # only for folders without splits/
test_fraction: 0.1
seed: ${seed}
limit_scenes: null       # cap scenes per split (quick runs)
cache: ram               # ram: decode each training scene once, keep it in RAM (checked against free memory) | none
val_subset: null         # N: validate on a fixed N-scene subset during fit (every epoch), the full split after fit
aug:                     # YOLOv5 hyp.scratch-low
  hsv_h: 0.015
  hsv_s: 0.7
  hsv_v: 0.4
  degrees: 0.0
  translate: 0.1
  scale: 0.5
  fliplr: 0.5
  flipud: 0.0
  mosaic: 1.0
