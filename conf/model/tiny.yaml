# For tests: seconds to train, same structure.
encoder_width: 16
latent_dim: 32
decoder_width: 32
n_blocks: 2
knn: 8
normalize_scale: true
normalize_latent: true
input_scale: 10.0
edge_normalize: false
vn_slope: 0.2
init_gain: 1.0
radial_input: true
pooling: mean
canonical_head: false
frame_head: false
canonical_descriptor_weight: 0.0
