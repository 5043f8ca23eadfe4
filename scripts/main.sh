#!/usr/bin/env bash
# The main job: set up; the data stages (objects -> sdf -> ndf_data) for all five categories on the
# quick profile into outputs/quick/; demonstrations of the three tasks; then a few upright trials
# per task of the oracle (checks the harness), Patch Match and R-NDF (with the checkpoints and
# targets committed under models/), printing one table.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
. .venv/bin/activate
cats=mug,bowl,bottle,rack,container
tasks=(mug_on_rack bowl_on_mug bottle_in_container)
root=outputs/quick
start=$(date +%s)
quiet() { grep -v -e '^pybullet build time' -e 'Open3D WARNING' || true; }
for stage in make_objects make_sdf make_ndf_data; do
  python -m pipelines.$stage --multirun category=$cats profile=quick data_root=$root \
    hydra.sweep.dir=outputs/hydra/main/$stage hydra/hydra_logging=none 2>&1 | quiet
done
echo "main: data stages done in $(( $(date +%s) - start )) s; outputs under $root/{objects,sdf,ndf_data}"
for t in "${tasks[@]}"; do
  python -m pipelines.make_demos task=$t profile=quick data_root=$root 2>&1 | quiet
done
table=outputs/main/table.md
mkdir -p outputs/main
: > $table.tmp
for t in "${tasks[@]}"; do
  for m in oracle patch_match $( [ -f models/targets_$t.pt ] && echo rndf ); do
    out=outputs/main/$t/${m}_upright
    python -m pipelines.evaluate task=$t method=$m eval.pose=upright eval.n_trials=3 eval.seed=123 \
      profile=quick data_root=$root eval.out_dir=$out 2>&1 | quiet > /dev/null
    tail -n 1 $out/table.md >> $table.tmp
  done
done
{ echo "| task | pose | method | success | contact | upright | no penetration | in place | trials | s / trial |"
  echo "|---|---|---|---|---|---|---|---|---|---|"; cat $table.tmp; } > $table && rm $table.tmp
cat $table
[ -f models/targets_mug_on_rack.pt ] || echo "main: no R-NDF rows: release checkpoints and targets are not committed yet (see docs/ndf.md, \"Release checkpoints\")"
echo "main: done in $(( $(date +%s) - start )) s; per-trial records under outputs/main/<task>/<method>_upright/"
