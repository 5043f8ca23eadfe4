# python -m pipelines.eval_keypoints category=mug
defaults:
  - config
  - category: mug
  - _self_

checkpoint: models/ndf_${category.name}.ckpt
objects_dir: ${objects.out_dir}
out_path: models/ndf_${category.name}.keypoints.json
threads: 2
gate:
  n_pairs: 50
  query_std: 0.015
  n_query: 500
  n_points: 1000
  n_inits: 10
  n_iters: 150
  lr: 0.01
  procrustes_inits: 4
  seed: 0
