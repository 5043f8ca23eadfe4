# @package eval.localize
# Random initial poses, as the paper localises: 10 inits, 150 Adam steps on all 500 query points,
# the 5 best going on after 50. For NDFs without a frame head (model=paper, model=tiny); ~20x the
# time of eval/localize=frames.
defaults:
  - /schema/localize@_here_     # rndf.inference.relation.LocalizeSettings: every other key
  - _self_

surface_weight: 0.3
prune_after: 50
prune_keep: 5
