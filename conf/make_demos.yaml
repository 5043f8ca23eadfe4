# python -m pipelines.make_demos task=mug_on_rack [n_demos=10]
defaults:
  - config
  - task: mug_on_rack
  - _self_

objects_dir: ${objects.out_dir}
split: train                  # demonstrations use train instances only
n_demos: 10
out_dir: ${data_root}/demos/${task.name}
