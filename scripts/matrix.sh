#!/bin/bash
# The evaluation matrix on the test split: every task x pose for the methods given, 100 trials per
# cell (the default profile), one torch thread per process so that two cells share 2 cores.
#   scripts/matrix.sh rndf oracle            # methods (conf/method/); cells with a finished metrics.json are skipped
#   CELLS="mug_on_rack/upright bowl_on_mug/arbitrary" scripts/matrix.sh rndf_ebm
#   ROOT=metrics/speed/previous_defaults EXTRA="eval/localize=random eval.local_registration.tolerance=1e-05" \
#     scripts/matrix.sh rndf                 # the same cells at other settings, kept beside the matrix
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
TASKS=(mug_on_rack bowl_on_mug bottle_in_container)
POSES=(upright arbitrary both_arbitrary)
ROOT=${ROOT:-metrics/matrix}
read -r -a extra <<< "${EXTRA:-}"
cells=${CELLS:-$(for t in "${TASKS[@]}"; do for p in "${POSES[@]}"; do echo "$t/$p"; done; done)}
for method in "$@"; do
  for cell in $cells; do
    task=${cell%/*}; pose=${cell#*/}; out=$ROOT/$task/$pose/$method
    if [ -f "$out/metrics.json" ]; then echo "matrix: $out done"; continue; fi
    OMP_NUM_THREADS=1 $PY -m pipelines.evaluate task="$task" eval.pose="$pose" method="$method" \
      eval.threads=1 eval.out_dir="$out" hydra.run.dir="outputs/hydra/$out" "${extra[@]}"
  done
done
