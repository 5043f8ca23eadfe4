# The reference sizes (the NDF paper's architecture): descriptors of 2049 dimensions.
encoder_width: 128
latent_dim: 256
decoder_width: 256
n_blocks: 5
knn: 20
normalize_scale: false
normalize_latent: false   # the reference; see conf/model/default.yaml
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
