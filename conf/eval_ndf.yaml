# python -m pipelines.eval_ndf category=mug
defaults:
  - config
  - category: mug
  - /schema/gate@gate      # rndf.evaluation.keypoints.TransferConfig: every other key
  - _self_

checkpoint: models/ndf_${category.name}.ckpt
objects_dir: ${objects.out_dir}
out_path: models/ndf_${category.name}.eval.json
reconstruction_points: 100000
threads: 2
gate:
  n_pairs: ${profile.keypoints.n_pairs}
  n_iters: ${profile.keypoints.n_iters}
