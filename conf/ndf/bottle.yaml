# @package _global_
# The bottle's release NDF (models/ndf_bottle.ckpt): `python -m pipelines.train_ndf category=bottle`, one run of
# the profile's train_ndf; no part head, the descriptors pass the gate without one
defaults:
  - label_free
