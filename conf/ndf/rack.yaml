# @package _global_
# The rack's release NDF (models/ndf_rack.ckpt): `python -m pipelines.train_ndf category=rack`, one run of
# the profile's train_ndf; no part head, the descriptors pass the gate without one
defaults:
  - label_free
