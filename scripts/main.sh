#!/usr/bin/env bash
# The main job: set up, then run the data stages (objects -> sdf -> ndf_data) for all five
# categories on the quick profile into outputs/quick/. Later stages extend this job.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
. .venv/bin/activate
cats=mug,bowl,bottle,rack,container
root=outputs/quick
start=$(date +%s)
for stage in make_objects make_sdf make_ndf_data; do
  python -m pipelines.$stage --multirun category=$cats profile=quick data_root=$root \
    hydra.sweep.dir=outputs/hydra/main/$stage hydra/hydra_logging=none 2>&1 | grep -v '^pybullet build time'
done
echo "main: data stages done in $(( $(date +%s) - start )) s; outputs under $root/{objects,sdf,ndf_data}"
