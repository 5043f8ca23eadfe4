# python -m pipelines.build_grasps task=mug_on_rack
# The child's grasp target (rndf/robot/grasp.py): each demo's child, where it stood before it was
# placed, grasped by the task's `grasp` rule; the child NDF's descriptors at the hand's query points.
defaults:
  - config
  - task: mug_on_rack
  - _self_

demos_dir: ${data_root}/demos/${task.name}
child_checkpoint: models/ndf_${oc.select:task.child.ndf,${task.child.category}}.ckpt
out_path: models/grasps_${task.name}.pt
n_query: 300             # query points in the hand frame (two thirds between the fingers)
n_points: 1000           # each demo's child cloud subsampled to this many points
threads: 2
