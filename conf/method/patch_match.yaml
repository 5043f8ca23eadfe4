# @package _global_
# The baseline: the demo's placement carried over by registering the demo's clouds onto the observed
# ones (FPFH + RANSAC, then ICP; eval.patch_match), then the clearance step
eval:
  method: patch_match
