# python -m pipelines.report [out_dir=docs]: docs/results.md from the committed metrics
metrics_dir: metrics
out_dir: docs
