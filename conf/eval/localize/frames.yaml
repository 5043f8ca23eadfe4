# @package eval.localize
# The default localisation: one init where the demos' query pose lies in the object frame the NDF's
# frame head predicts (targets' frame_query_*), a few Adam steps on 128 of the query points.
# Needs NDFs with a frame head (model.frame_head=true, the default model); otherwise: eval/localize=random.
# Chosen on the val split: benchmarks/relation_speed.py, metrics/speed/.
defaults:
  - /schema/localize@_here_     # rndf.inference.relation.LocalizeSettings: every other key
  - _self_

n_inits: 1
n_iters: 20
n_query: 128            # a random subset of the query set (null: all 500)
surface_weight: 0.3     # weight of the query points' distances to the cloud (targets' distance_*)
frame_inits: 1          # inits from the targets' query frames (the rest random)
