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
part_head: 0                # > 0: a head for the offsets to this many category.part_frames (conf/ndf/<c>.yaml turns it on)
part_offset: false
part_descriptor_weight: 0.0
