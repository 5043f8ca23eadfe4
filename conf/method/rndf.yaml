# @package _global_
# R-NDF at the defaults: both localisations, the local registration where the task turns it on,
# the clearance step (conf/evaluate.yaml eval.*)
eval:
  method: rndf
