#!/usr/bin/env bash
# The reproduction study: every method x 20 seeds on the cart-pole, Reacher-v2 and
# the 3-link reacher, with the paper's settings (Info runs all iterations; the
# report marks where the paper's Info stopped). Two jobs at a time (joblib), one
# torch thread each.
#
#   bash benchmarks/study.sh [SYSTEM ...]        # default: cartpole reacher2 reacher3
#   SEEDS=0-4 bash benchmarks/study.sh cartpole  # fewer seeds (a range a-b)
#   ONLY_RUNS=1 bash benchmarks/study.sh         # the runs only, no reports
#
# Resumable: the runs live in results/<system>/runs/<method>_seed<k>/, and a
# re-launch runs only the jobs whose metrics.jsonl does not yet reach the last
# iteration; an interrupted job continues from its checkpoint (resume=auto).
# metrics.jsonl and config.yaml of each run are committed; checkpoints, data and
# TensorBoard files are not (results/.gitignore). Then, per system, the report
# (results/<system>/report.md, CSVs, figures) and the README's results section.
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL=disable OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
if [[ $# -eq 0 ]]; then set -- cartpole reacher2 reacher3; fi
methods=($(python -m glx.methods.catalog | tr , " "))   # every method of conf/method/
range=${SEEDS:-0-19}
seeds=$(seq -s, "${range%-*}" "${range#*-}")

results=${RESULTS:-results}   # RESULTS=/elsewhere/results: write the runs there
for system in "$@"; do
  runs=$results/$system/runs
  for method in "${methods[@]}"; do
    # the seeds of this cell still to run (finished ones are skipped)
    todo=$(python benchmarks/study_todo.py "$runs" "$method" "$seeds")
    if [[ -z "$todo" ]]; then
      echo "$system $method: all seeds done"
      continue
    fi
    echo "$system $method: seeds $todo"
    python -m glx -m "system=$system" "method=$method" "seed=$todo" resume=auto \
      torch_threads=1 progress=false \
      hydra.sweep.dir="$runs" 'hydra.sweep.subdir=${hydra:runtime.choices.method}_seed${seed}' \
      hydra/launcher=joblib hydra.launcher.n_jobs=2
  done
  mark=()  # the paper ran Info for 4 iterations on the reachers (memory)
  [[ $system == cartpole ]] || mark=(--mark "4:the paper's Info stops (memory)")
  [[ -n "${ONLY_RUNS:-}" ]] || python -m glx.report "$runs" --out "$results/$system" "${mark[@]}"
done
[[ -n "${ONLY_RUNS:-}" ]] || python benchmarks/results_readme.py
