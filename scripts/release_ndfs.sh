#!/bin/bash
# The release NDFs from their declared configs (conf/ndf/<c>.yaml), at the default profile, two
# categories at a time with one torch thread each (2 cores). Each run resumes from its run
# directory models/training/ndf_<c>/ (Lightning's last.ckpt, run.json, CSV logs, snapshots): commit
# that directory to go on in another checkout or on another machine, where the data stages are
# regenerated from the same config first. A finished run writes models/ndf_<c>.ckpt and its
# metrics; eval_ndf then gates it (models/ndf_<c>.eval.json).
#   scripts/release_ndfs.sh                       # every category
#   CATS="mug container" scripts/release_ndfs.sh  # these
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
CATS=${CATS:-"mug container bowl bottle rack"}
export PY
mkdir -p outputs

one() {
  c=$1
  export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
  [ -f "data/objects/$c/manifest.json" ] || $PY -m pipelines.make_objects category="$c" hydra.run.dir="outputs/hydra/make_objects/$c"
  [ -f "data/sdf/$c/manifest.json" ] || $PY -m pipelines.make_sdf category="$c" hydra.run.dir="outputs/hydra/make_sdf/$c"
  [ -f "data/ndf_data/$c/manifest.json" ] || $PY -m pipelines.make_ndf_data category="$c" hydra.run.dir="outputs/hydra/make_ndf_data/$c"
  $PY -m pipelines.train_ndf category="$c" threads=1 progress_bar=false run_dir="models/training/ndf_$c" \
    hydra.run.dir="outputs/hydra/train_ndf/$c"
  $PY -m pipelines.eval_ndf category="$c" threads=1 hydra.run.dir="outputs/hydra/eval_ndf/$c"
}
export -f one
printf '%s\n' $CATS | xargs -P 2 -I{} bash -c 'one {} > "outputs/release_ndf_{}.log" 2>&1; echo "release_ndfs: {} exit $?"'
