#!/usr/bin/env bash
# The 50-pile pick-and-place benchmark of the README ("Box packing", "Push"): 50 random 10-drug piles (seeds
# 0-49) as two processes of 25 seeds (one per core; EPISODES=N: N each; FIRST_SEED=S: seeds S to S+2N-1), merged
# into outputs/bench/NAME and summarised there.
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
S0=${FIRST_SEED:-0}
for s in $S0 $((S0 + N)); do
  "$PY" -m inference perception="$PERCEPTION" episodes=$N seed=$s record=false progress=false out=${O}_s$s "$@" \
    > ${O}_s$s.log 2>&1 &
done
wait
mkdir -p "$O"
cat ${O}_s$S0/episodes.jsonl ${O}_s$((S0 + N))/episodes.jsonl > "$O/episodes.jsonl"
cat ${O}_s$S0/attempts.jsonl ${O}_s$((S0 + N))/attempts.jsonl > "$O/attempts.jsonl"
# the merged run finds every seed done (resumable): it only writes the summary
"$PY" -m inference perception="$PERCEPTION" episodes=$((2 * N)) seed=$S0 record=false progress=false out="$O" "$@" > "$O.log" 2>&1
echo "done $NAME: $O/summary.md"
