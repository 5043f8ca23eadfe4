# @package _global_
# The bowl's release NDF (models/ndf_bowl.ckpt): `python -m pipelines.train_ndf category=bowl`, one run of
# the profile's train_ndf; no part head, the descriptors pass the gate without one
defaults:
  - label_free
