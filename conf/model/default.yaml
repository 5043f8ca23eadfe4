# CPU default: a quarter of the paper's widths, kNN edge features, size-normalised input, and the
# training aids that make keypoints transfer at this size (docs/ndf.md, "Model"): no |x|^2
# decoder input, attention pooling, canonical-coordinate and frame heads, the canonical head's
# output (x 30) in the descriptor.
defaults:
  - /schema/ndf@_here_     # rndf.models.ndf.NDFConfig (the paper's sizes): every other key
  - _self_

encoder_width: 64
latent_dim: 128
decoder_width: 128
knn: 16
normalize_scale: true
normalize_latent: true
radial_input: false
pooling: attention
canonical_head: true
frame_head: true
canonical_descriptor_weight: 30.0
