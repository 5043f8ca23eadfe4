# python -m pipelines.make_ndf_data category=mug [n_workers=2]
defaults:
  - config
  - category: mug
  - _self_

objects_dir: ${objects.out_dir}
sdf_dir: ${sdf.out_dir}
out_dir: ${ndf_data.out_dir}
n_workers: 1   # worker processes; outputs do not depend on it
