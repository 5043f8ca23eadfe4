# @package _global_
# The mug's release NDF (models/ndf_mug.ckpt): `python -m pipelines.train_ndf category=mug`, one
# run of the profile's train_ndf with an offset part head for category.part_frames (handle, rim,
# bottom) whose output joins the descriptor x 10: it orients the mug about its handle and rim
# (docs/ndf.md, "Model")
model:
  part_head: 3
  part_offset: true
  part_descriptor_weight: 10.0
profile:
  train_ndf:
    part_weight: 1.0
