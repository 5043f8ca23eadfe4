# python -m pipelines.report [out_dir=docs]: docs/results.md and docs/img/*.png from the committed
# metrics, docs/configuration.md from conf/
metrics_dir: metrics
models_dir: models   # the NDF evaluations models/ndf_<category>.eval.json (the keypoint gate)
out_dir: docs
conf_dir: conf       # the configs docs/configuration.md describes
plots_dir: metrics/plots   # the CSVs of dvc.yaml's plots (dvc plots show)
