# Synthetic LR/HR scene pairs: <root>/scene_XXXXXX/{rgb_lr.png, rgb.png}, split files <root>/splits/{train,val,test}.txt
_target_: datasets.sr_data.SRDataModule
root: ${paths.data_dir}/synth/v1
source: pairs
scale: ${model.scale}
patch_size: 48           # LR patch side; HR patch = scale * 48
patches_per_image: 16    # random patches drawn from each training image per epoch
batch_size: 16
num_workers: 0
augment: true            # flips + rot90 (albumentations), the same for LR and HR
blur_sigma: [0.5, 1.2]   # only used by source=folder (as conf/datagen.yaml lowres)
noise_sigma: [1.0, 4.0]
max_val_images: null
seed: ${seed}
