# @package _global_
# R-NDF, then the relation energy's descent (eval.refine; the task's own in conf/refine/<task>.yaml),
# then the clearance step
eval:
  method: rndf_ebm
