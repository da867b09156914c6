# ANY folder of images (recursive): each image is the HR, the LR is made by blur -> noise -> downscale at load time.
# python -m training model=srcnn data=sr_folder data.root=/path/to/images
defaults:
  - sr_pairs
  - _self_

root: ${paths.data_dir}/images
source: folder
blur_sigma: 1.0          # Gaussian blur sigma (HR pixels) before downscaling
noise_sigma: 2.0         # additive Gaussian noise sigma, 0..255 units
