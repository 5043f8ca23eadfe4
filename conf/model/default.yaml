# CPU default: a quarter of the paper's widths, kNN edge features, size-normalised input.
encoder_width: 64
latent_dim: 128
decoder_width: 128
n_blocks: 5
knn: 16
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
