#!/usr/bin/env bash
# Table 2's study (YOLOv5 / +E-A-SPPFCSPC / +BiFPNC / YOLO-EASB x seeds 0, 1 at the recipe's budget:
# experiment=seg_cpu, 30 epochs, no wall-clock cap, validated every 3) trained in pieces into the paper report's
# seg_ablation folder, one process per seed, seed 0 of every variant first. Resumable: a scored run
# (runs/<variant>_s<seed>/eval.json) is skipped and a killed one resumes from its checkpoints/last.ckpt, so the
# ~11 CPU-hours (about 80 min a run on 2 cores) can be spread over several sittings, or run on a GPU with
# EXTRA="trainer=gpu". Then `python -m evaluation report=paper` renders the table (or this script's last call).
#   nohup scripts/table2_study.sh > outputs/table2.log 2>&1 &
# Two copies can share the 2 cores, a seed each at one thread (measured on Table 3's GR-ConvNet runs: 37 steps a
# minute each at one thread, against 21-30 alone at two):
#   SEEDS=0 THREADS=1 AGGREGATE=0 scripts/table2_study.sh & SEEDS=1 THREADS=1 AGGREGATE=0 scripts/table2_study.sh &
# Never two copies on the same seed: they would train the same run.
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL=${MUJOCO_GL:-egl}
OUT=${OUT:-reports/paper/seg_ablation}
EXTRA_ITEM=""
if [ -n "${EXTRA:-}" ]; then EXTRA_ITEM=",'$EXTRA'"; fi
BUDGET="report.budget=['experiment=seg_cpu','trainer.max_time=null'$EXTRA_ITEM]"
ONLY_ARG=()  # VARIANTS="'YOLO-EASB'" (comma-separated, quoted row names): only these rows now
if [ -n "${VARIANTS:-}" ]; then ONLY_ARG=("report.only=[$VARIANTS]"); fi
THREADS_ARG=()
if [ -n "${THREADS:-}" ]; then THREADS_ARG=("torch_threads=$THREADS" "report.eval.threads=$THREADS"); fi
for seed in ${SEEDS:-0 1}; do
  echo "== $(date -u +%FT%TZ) seed $seed -> $OUT/runs"
  python -m evaluation report=seg_ablation report_dir="$OUT" "$BUDGET" "report.seeds=[$seed]" "${ONLY_ARG[@]}" "${THREADS_ARG[@]}"
done
if [ "${AGGREGATE:-1}" = 1 ]; then
  python -m evaluation report=seg_ablation report_dir="$OUT" "$BUDGET"
fi
