# python -m pipelines.report [out_dir=docs]: docs/results.md and docs/img/*.png from the committed metrics
metrics_dir: metrics
models_dir: models   # the NDF evaluations models/ndf_<category>.eval.json (the keypoint gate)
out_dir: docs
