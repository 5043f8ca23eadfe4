# @package _global_
# The Pose Regression baseline (R-NDF supp. A5.3): T_B regressed by an MLP from the two clouds' NDF
# embeddings (eval.pose_regression, pipelines.train_pose_regression), then the clearance step
eval:
  method: pose_regression
