# python -m pipelines.build_patches task=bowl_on_mug
# The demos' points around the query set, in the query frame, at the poses the targets' alignment found:
# what eval.local_registration registers onto the test clouds (rndf/inference/local_registration.py).
defaults:
  - config
  - task: mug_on_rack
  - _self_

demos_dir: ${data_root}/demos/${task.name}
targets: models/targets_${task.name}.pt
out_path: models/patches_${task.name}.pt
radius: 0.05             # metres around the query origin
child_radius: null       # the child's, when it differs (a large one: the whole child)
voxel: 0.003             # the patches are voxel-downsampled to this
