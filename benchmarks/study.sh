#!/usr/bin/env bash
# The study: every method x 20 seeds on the cart-pole, Reacher-v2 and the 3-link
# reacher, with the paper's settings (Info runs all iterations; the report marks where
# the paper's Info stopped), and its ablations. Two jobs at a time (joblib), one torch
# thread each.
#
#   bash benchmarks/study.sh [SYSTEM ...]        # default: cartpole reacher2 reacher3
#   SEEDS=0-4 bash benchmarks/study.sh cartpole  # fewer seeds (a range a-b)
#   METHODS="reach mi" bash benchmarks/study.sh  # some methods (default: all of conf/method/)
#   ABLATION=delta bash benchmarks/study.sh      # model.target=delta (runs_delta/)
#   ABLATION=drop bash benchmarks/study.sh cartpole   # model.drop_invariant=true (runs_drop/)
#   ONLY_RUNS=1 bash benchmarks/study.sh         # the runs only, no reports
#
# Resumable: the runs live in results/<system>/runs[_<ablation>]/<method>_seed<k>/, and a
# re-launch runs only the jobs whose metrics.jsonl does not yet reach the last
# iteration; an interrupted job continues from its checkpoint (resume=auto).
# config.yaml, run.json and metrics.jsonl of each run are committed, and paths.npz of
# seed 0 (the trajectory figures); checkpoints, data and TensorBoard files are not
# (results/.gitignore). Then, per system, the report (results/<system>/[<ablation>/]
# report.md, CSVs, figures) and the README's results sections.
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL=disable OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
if [[ $# -eq 0 ]]; then set -- cartpole reacher2 reacher3; fi
read -r -a methods <<< "${METHODS:-$(python -m glx.methods.catalog | tr , ' ')}"
range=${SEEDS:-0-19}
seeds=$(seq -s, "${range%-*}" "${range#*-}")
ablation=${ABLATION:-}
extra=()
if [[ -n $ablation ]]; then  # its setting, from the one list (benchmarks/scoring.py)
  setting=$(cd benchmarks && python -c "import sys; from scoring import ABLATIONS as A
print(A.get(sys.argv[1], ''))" "$ablation")
  if [[ -z $setting ]]; then
    echo "ABLATION must be one of $(cd benchmarks && python -c "from scoring import ABLATIONS
print(', '.join(ABLATIONS))"), got $ablation" >&2
    exit 2
  fi
  read -r -a extra <<< "$setting"
fi

results=${RESULTS:-results}   # RESULTS=/elsewhere/results: write the runs there
for system in "$@"; do
  runs=$results/$system/runs${ablation:+_$ablation}
  for method in "${methods[@]}"; do
    # the seeds of this cell still to run (finished ones are skipped)
    todo=$(python benchmarks/study_todo.py "$runs" "$method" "$seeds")
    if [[ -z "$todo" ]]; then
      echo "$system${ablation:+ $ablation} $method: all seeds done"
      continue
    fi
    echo "$system${ablation:+ $ablation} $method: seeds $todo"
    python -m glx -m "system=$system" "method=$method" "seed=$todo" "${extra[@]}" resume=auto \
      torch_threads=1 progress=false \
      hydra.sweep.dir="$runs" 'hydra.sweep.subdir=${hydra:runtime.choices.method}_seed${seed}' \
      hydra/launcher=joblib hydra.launcher.n_jobs=2
  done
  mark=()  # the paper ran Info for 4 iterations on the reachers (memory)
  [[ $system == cartpole ]] || mark=(--mark "4:the paper's Info stops (memory)")
  out=$results/$system${ablation:+/$ablation}
  [[ -n "${ONLY_RUNS:-}" ]] || python -m glx.report "$runs" --out "$out" "${mark[@]}"
done
[[ -n "${ONLY_RUNS:-}" ]] || python benchmarks/results_readme.py
