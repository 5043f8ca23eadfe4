# @package eval.localize
# The default localisation: one init where the demos' query pose lies in the object frame the NDF's
# frame head predicts (targets' frame_query_*), a few Adam steps on 128 of the query points.
# Needs NDFs with a frame head (model.frame_head=true, the default model); otherwise: eval/localize=random.
# Chosen on the val split: benchmarks/relation_speed.py, metrics/speed/.
n_inits: 1
n_iters: 20
lr: 0.01
lr_final: null          # the step size falls to this along a half cosine (null: lr throughout)
n_points: 1000          # each cloud subsampled to this many points
n_query: 128            # a random subset of the query set (null: all 500)
reach: null             # keep the query origin within reach x the cloud's radius of its centroid
surface_weight: 0.3     # weight of the query points' distances to the cloud (targets' distance_*)
surface_clip: 0.1       # metres
prune_after: null       # after this many iterations (a list: in stages) only the prune_keep best inits go on
prune_keep: null
frame_inits: 1          # inits from the targets' query frames (the rest random)
# roles whose frame inits also start turned by each of turns_deg about the query frame's x and y
# axes (two more inits per turn; 180: upside down) and the weight of the parent's up prior that
# chooses among them when the parent rests on the table (rndf.inference.relation.infer_relation;
# docs/relational.md)
flip_roles: []
turns_deg: [180.0]
up_weight: 0.0
support_gap: 0.01       # metres: a parent cloud this close to the table top rests on it
