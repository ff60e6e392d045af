#!/usr/bin/env bash
# Wall time of whole runs, one at a time (nothing else running), seed 0, paper settings:
# the five methods on the cart-pole, iGlob and random on both reachers. ~15 min.
#   bash benchmarks/timings.sh [OUT_DIR]
set -euo pipefail
out=${1:-outputs/timings}
export MUJOCO_GL=disable
mkdir -p "$out"
table="$out/timings.md"
echo "| system | method | wall s | fit s | plan s | final exploration ratio |" > "$table"
echo "|---|---|---|---|---|---|" >> "$table"
for spec in "cartpole random" "cartpole sepa" "cartpole info" "cartpole glob" "cartpole iglob" \
            "reacher2 iglob" "reacher2 random" "reacher3 iglob" "reacher3 random"; do
  set -- $spec
  dir="$out/$1_$2"
  start=$(date +%s.%N)
  python -m glx system="$1" method="$2" seed=0 progress=false hydra.run.dir="$dir" > "$dir.log" 2>&1
  wall=$(python -c "print(f'{$(date +%s.%N) - $start:.1f}')")
  python - "$dir" "$1" "$2" "$wall" >> "$table" <<'PY'
import sys
from glx.logging import read_metrics
d, system, method, wall = sys.argv[1:]
rs = read_metrics(f"{d}/metrics.jsonl")
fit = sum(r["time"]["fit"] for r in rs)
plan = sum(r["time"]["plan"] for r in rs)
print(f"| {system} | {method} | {wall} | {fit:.1f} | {plan:.1f} | {rs[-1]['exploration_ratio']:.3g} |")
PY
done
cat "$table"
