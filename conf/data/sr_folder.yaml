# ANY folder of images (recursive): each image is the HR, the LR is made by blur -> noise -> downscale at load time.
# python -m training model=srcnn data=sr_folder data.root=/path/to/images
defaults:
  - sr_pairs
  - _self_

root: ${paths.data_dir}/images
auto_generate: null      # your images: never generated
source: folder
blur_sigma: [0.5, 1.2]   # Gaussian blur sigma (HR pixels), drawn per image; generator default
noise_sigma: [1.0, 4.0]  # additive Gaussian noise std on the LR, 0..255 units, drawn per image
