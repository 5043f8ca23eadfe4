# @package eval.localize
# Random initial poses, as the paper localises: 10 inits, 150 Adam steps on all 500 query points,
# the 5 best going on after 50. For NDFs without a frame head (model=paper, model=tiny); ~20x the
# time of eval/localize=frames.
n_inits: 10
n_iters: 150
lr: 0.01
lr_final: null
n_points: 1000
n_query: null
reach: null
surface_weight: 0.3
surface_clip: 0.1
prune_after: 50
prune_keep: 5
frame_inits: 0
