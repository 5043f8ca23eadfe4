# @package eval.refine
# mug_on_multi_rack's test-time refinement (eval.method=rndf_ebm), merged into eval.refine:
# mug_on_rack's (the same mugs on pegs alike; conf/refine/mug_on_rack.yaml says how it was chosen)
dof: rigid
max_step_translation: 0.001
max_step_rotation: 0.005
