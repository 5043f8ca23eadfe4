# @package _global_
# The container's release NDF (models/ndf_container.ckpt): `python -m pipelines.train_ndf
# category=container`, one run of the profile's train_ndf with an offset part head for the floor
# frame whose output joins the descriptor x 30: it holds the floor frame off the walls
# (docs/ndf.md, "Model")
model:
  part_head: 1
  part_offset: true
  part_descriptor_weight: 30.0
profile:
  train_ndf:
    part_weight: 1.0
