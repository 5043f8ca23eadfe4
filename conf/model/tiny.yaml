# For tests: seconds to train, same structure.
defaults:
  - /schema/ndf@_here_     # rndf.models.ndf.NDFConfig: every other key
  - _self_

encoder_width: 16
latent_dim: 32
decoder_width: 32
n_blocks: 2
knn: 8
normalize_scale: true
normalize_latent: true
