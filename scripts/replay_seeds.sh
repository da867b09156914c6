#!/usr/bin/env bash
# Re-run chosen piles one episode each (the episodes are deterministic per seed), e.g. the ones a bench lost
# grasps on, to read their attempts' `truth` (SimCell.grasp_truth) or compare a setting on them (stop 37):
#   NAME=slide SEEDS="55 61 64" EXTRA="pipeline.grasp.centre_slide=true" scripts/replay_seeds.sh [learned|oracle]
# -> outputs/forensics/NAME/s<seed>/{attempts,episodes}.jsonl. Two calls with halves of SEEDS use both cores.
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL=${MUJOCO_GL:-egl} OMP_NUM_THREADS=1
PY=${PYTHON:-.venv/bin/python}
O=outputs/forensics/${NAME:?NAME=... names the output folder}
mkdir -p "$O"
for s in ${SEEDS:?SEEDS=\"...\" lists the pile seeds}; do
  # shellcheck disable=SC2086  # EXTRA holds several overrides
  "$PY" -m inference perception="${1:-learned}" episodes=1 seed="$s" record=false progress=false out="$O/s$s" \
    ${EXTRA:-} > "$O/s$s.log" 2>&1 || echo "seed $s failed: see $O/s$s.log" >&2
done
echo "done $NAME: $O"
