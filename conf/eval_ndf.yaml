# python -m pipelines.eval_ndf category=mug
defaults:
  - config
  - category: mug
  - _self_

checkpoint: models/ndf_${category.name}.ckpt
objects_dir: ${objects.out_dir}
out_path: models/ndf_${category.name}.eval.json
reconstruction_points: 100000
threads: 2
gate:
  n_pairs: ${profile.keypoints.n_pairs}
  query_std: 0.015
  n_query: 500
  n_points: 1000
  n_inits: 10
  n_iters: ${profile.keypoints.n_iters}
  lr: 0.01
  procrustes_inits: 0     # latent-Procrustes inits start in wrong low-loss basins (docs/ndf.md, "The keypoint gate")
  seed: 0
  same_instance: false    # true: B is A's own instance in another pose (view, not shape; docs/ndf.md)
