#!/bin/bash
# The evaluation matrix on the test split: every task x pose for the methods given, 100 trials per
# cell (the default profile), one torch thread per process so that two cells share 2 cores.
#   scripts/matrix.sh rndf oracle            # methods; cells with a finished metrics.json are skipped
#   CELLS="mug_on_rack/upright bowl_on_mug/arbitrary" scripts/matrix.sh rndf_ebm
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
TASKS=(mug_on_rack bowl_on_mug bottle_in_container)
POSES=(upright arbitrary both_arbitrary)
cells=${CELLS:-$(for t in "${TASKS[@]}"; do for p in "${POSES[@]}"; do echo "$t/$p"; done; done)}
for method in "$@"; do
  for cell in $cells; do
    task=${cell%/*}; pose=${cell#*/}; out=metrics/matrix/$task/$pose/$method
    if [ -f "$out/metrics.json" ]; then echo "matrix: $out done"; continue; fi
    OMP_NUM_THREADS=1 $PY -m pipelines.evaluate task="$task" eval.pose="$pose" eval.method="$method" \
      eval.threads=1 eval.out_dir="$out" hydra.run.dir="outputs/hydra/matrix/$task/$pose/$method"
  done
done
