#!/bin/bash
# R-NDF on the real-mesh development set (scripts/make_dev_meshes.py -> data/dev_meshes): every task
# with its real-mesh sides imported (task.<role>.mesh_dir; the rack stays procedural), upright and
# arbitrary, 20 trials per cell, one torch thread. Development and validation only, never reported
# as test figures.
#   scripts/real_meshes.sh                     # cells with a finished metrics.json are skipped
#   ROOT=metrics/real_meshes/hypotheses EXTRA="eval.localize.flip_roles=[parent] eval.localize.up_weight=0.1" scripts/real_meshes.sh
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
MESHES=${MESHES:-data/dev_meshes}
ROOT=${ROOT:-metrics/real_meshes/defaults}
N=${N:-20}
METHOD=${METHOD:-rndf}
read -r -a extra <<< "${EXTRA:-}"
[ -d "$MESHES/mug" ] || $PY scripts/make_dev_meshes.py --out "$MESHES"
declare -A sides=(
  [mug_on_rack]="task.child.mesh_dir=$MESHES/mug"
  [bowl_on_mug]="task.parent.mesh_dir=$MESHES/mug task.child.mesh_dir=$MESHES/bowl"
  [bottle_in_container]="task.parent.mesh_dir=$MESHES/container task.child.mesh_dir=$MESHES/bottle"
)
for task in bowl_on_mug bottle_in_container mug_on_rack; do
  for pose in upright arbitrary; do
    out=$ROOT/$task/$pose/$METHOD
    if [ -f "$out/metrics.json" ]; then echo "real meshes: $out done"; continue; fi
    read -r -a mesh_dirs <<< "${sides[$task]}"
    OMP_NUM_THREADS=1 $PY -m pipelines.evaluate task="$task" eval.pose="$pose" method="$METHOD" eval.n_trials="$N" \
      eval.threads=1 eval.out_dir="$out" hydra.run.dir="outputs/hydra/$out" "${mesh_dirs[@]}" "${extra[@]}"
  done
done
