#!/usr/bin/env bash
# Every method on the cart-pole, 5 seeds, with the paper's GP input (y kept)
# and with the invariant dimension y dropped: 50 runs, two at a time (joblib),
# ~15 min on 2 cores. Results: benchmarks/results/cartpole_5seeds.md.
#   bash benchmarks/compare_cartpole.sh [SWEEP_DIR]
set -euo pipefail
dir=${1:-benchmarks/results/cartpole_5seeds}
export MUJOCO_GL=disable
python -m glx -m "method=$(python -m glx.methods.catalog)" seed=0,1,2,3,4 \
  model.drop_invariant=false,true torch_threads=1 progress=false hydra.sweep.dir="$dir" \
  hydra/launcher=joblib hydra.launcher.n_jobs=2
python -m glx.report "$dir"
