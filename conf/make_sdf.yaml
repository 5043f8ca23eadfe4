# python -m pipelines.make_sdf category=mug
defaults:
  - config
  - category: mug
  - _self_

objects_dir: ${objects.out_dir}
out_dir: ${sdf.out_dir}
