# @package eval.refine
# bowl_on_mug's test-time refinement (eval.method=rndf_ebm), merged into eval.refine: the task's
# energy, trained to turn the bowl only (conf/task/bowl_on_mug.yaml, ebm_training), 0.01 rad per
# step, chosen on 30 train trials (seed 7, upright, after the registration; docs/ebm.md,
# "At evaluation")
dof: rotation
max_step_rotation: 0.01
