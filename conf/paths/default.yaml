root_dir: ${oc.env:PROJECT_ROOT,${hydra:runtime.cwd}}
data_dir: ${paths.root_dir}/data
output_root: ${paths.root_dir}/outputs
output_dir: ${hydra:runtime.output_dir}
models_dir: ${paths.root_dir}/models
