#!/usr/bin/env bash
# The 50-pile pick-and-place benchmark of the README ("Box packing", "Push"): 50 random 10-drug piles (seeds
# 0-49) as two processes of 25 seeds (one per core; EPISODES=N: N each), merged into outputs/bench/NAME and
# summarised there.
#   scripts/picking_bench.sh learned|oracle NAME [python -m inference overrides...]
#   python scripts/picking_compare.py NAME [NAME...]      # success, declutter, cycle times side by side
# About 10 min (oracle) or 20 min (learned) on 2 free cores. Resumable: finished seeds are skipped.
set -euo pipefail
cd "$(dirname "$0")/.."
PERCEPTION=$1; NAME=$2; shift 2
export MUJOCO_GL=${MUJOCO_GL:-egl} OMP_NUM_THREADS=1
PY=${PYTHON:-.venv/bin/python}
O=outputs/bench/$NAME
N=${EPISODES:-25}
for s in 0 $N; do
  "$PY" -m inference perception="$PERCEPTION" episodes=$N seed=$s record=false progress=false out=${O}_s$s "$@" \
    > ${O}_s$s.log 2>&1 &
done
wait
mkdir -p "$O"
cat ${O}_s0/episodes.jsonl ${O}_s$N/episodes.jsonl > "$O/episodes.jsonl"
cat ${O}_s0/attempts.jsonl ${O}_s$N/attempts.jsonl > "$O/attempts.jsonl"
# the merged run finds every seed done (resumable): it only writes the summary
"$PY" -m inference perception="$PERCEPTION" episodes=$((2 * N)) seed=0 record=false progress=false out="$O" "$@" > "$O.log" 2>&1
echo "done $NAME: $O/summary.md"
