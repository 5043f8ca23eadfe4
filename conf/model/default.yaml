# CPU default: a quarter of the paper's widths, kNN edge features, size-normalised input, and the
# training aids that make keypoints transfer at this size (docs/ndf.md, "Model"): no |x|^2
# decoder input, attention pooling, canonical-coordinate and frame heads, the canonical head's
# output (x 30) in the descriptor.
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
radial_input: false
pooling: attention
canonical_head: true
frame_head: true
canonical_descriptor_weight: 30.0
part_head: 0                # > 0: a head for the offsets to this many category.part_frames (conf/ndf/<c>.yaml turns it on)
part_offset: false
part_descriptor_weight: 0.0
