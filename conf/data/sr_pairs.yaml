# Synthetic LR/HR scene pairs: <root>/scene_XXXXXX/{rgb_lr.png, rgb.png}, split files <root>/splits/{train,val,test}.txt
_target_: datasets.sr_data.SRDataModule
root: ${paths.synth_default.root}
auto_generate: ${paths.synth_default}   # missing default root -> generated on first use; null: never
source: pairs
scale: ${model.scale}
patch_size: 48           # LR patch side; HR patch = scale * 48
patches_per_image: 16    # random patches drawn from each training image per epoch
batch_size: 16
num_workers: 0
augment: true            # flips + rot90 (albumentations), the same for LR and HR
lr_source: file          # file: the generator's rgb_lr.png | degrade: LR re-made from rgb.png at load time with
                         # the range below (experiment=sr_default trains on a range that includes the clean image)
blur_sigma: [0.5, 1.2]   # source=folder or lr_source=degrade (default: as conf/datagen.yaml lowres)
noise_sigma: [1.0, 4.0]
clean_fraction: 0.0      # probability of the clean x k downscale (blur 0, noise 0) per image
texture_images: 0        # procedural textures (datasets/sr_textures.py: grain, bricks, gratings, print) added to
                         # the TRAIN split, degraded with the range above; 0: none
texture_size: 192        # their HR side in pixels
texture_soft_fraction: 0.0   # share of the textures blurred before degradation (a soft lens: the HR itself is soft)
hr_soft_fraction: 0.0    # share of the TRAIN scenes / photos whose HR is blurred before its LR is made (soft edges
                         # can be the truth; datasets.sr_data.soften_hr); needs lr_source=degrade for scenes
hr_soft_sigma: [1.6, 3.0]   # that blur's sigma range in HR pixels (wider than the degradation's own blur <= 1.2)
max_val_images: null
seed: ${seed}
