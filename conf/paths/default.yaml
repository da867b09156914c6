root_dir: ${oc.env:PROJECT_ROOT,${hydra:runtime.cwd}}
data_dir: ${paths.root_dir}/data
output_root: ${paths.root_dir}/outputs
output_dir: ${hydra:runtime.output_dir}
models_dir: ${paths.root_dir}/models
# The default synthetic set that every default data / report config reads (the CPU recipes' set, 2100/600/300).
# Generated on first use when missing (sim_datagen/default_set.py):  python -m sim_datagen out=data/synth/v2 \
#   n_scenes=3000 seed=0 (the same scenes as the sharded recipe command). Point data.root elsewhere for other data.
synth_default:
  root: ${paths.data_dir}/synth/v2
  n_scenes: 3000
  seed: 0
