# python -m pipelines.train_ndf category=mug [model=paper profile=paper]
defaults:
  - config
  - category: mug
  - _self_

data_dir: ${ndf_data.out_dir}/${category.name}
run_dir: outputs/train_ndf/${category.name}   # Lightning checkpoints (resume) and CSV logs
release_path: models/ndf_${category.name}.ckpt
resume: true    # continue from run_dir/checkpoints/last.ckpt when it exists
init_from: null # a release checkpoint to fine-tune from (same category and model); ignored on resume
threads: 2
