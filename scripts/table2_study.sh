#!/usr/bin/env bash
# Table 2's study (YOLOv5 / +E-A-SPPFCSPC / +BiFPNC / YOLO-EASB x seeds 0, 1 at the recipe's budget:
# experiment=seg_cpu, 30 epochs, no wall-clock cap, validated every 3) trained in pieces into the paper report's
# seg_ablation folder, one process per seed, seed 0 of every variant first. Resumable: a scored run
# (runs/<variant>_s<seed>/eval.json) is skipped and a killed one resumes from its checkpoints/last.ckpt, so the
# 8 runs (80-175 min each on 2 cores, by host) can be spread over several sittings, or run on a GPU with
# EXTRA="trainer=gpu". Then `python -m evaluation report=paper` renders the table (or this script's last call).
#   nohup scripts/table2_study.sh > outputs/table2.log 2>&1 &
# JOBS=N trains N runs at a time, each process at THREADS (default 1 when N > 1) claiming the next run nobody
# holds (runs/<run>/.lock names the live process training it; a dead holder's lock is taken over), then renders
# the table once all are done. On 2 cores two runs at one thread each gave ~1.2x the throughput of one at two
# (stop 36: YOLOv5 29-36 and YOLO-EASB 18-20 steps a minute side by side; YOLO-EASB alone at two threads: 45):
#   JOBS=2 nohup scripts/table2_study.sh > outputs/table2.log 2>&1 &
# SEEDS="0 1" and VARIANTS="'YOLOv5','YOLO-EASB'" (quoted row names) restrict what this call trains.
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL=${MUJOCO_GL:-egl}
OUT=${OUT:-reports/paper/seg_ablation}
EXTRA_ITEM=""
if [ -n "${EXTRA:-}" ]; then EXTRA_ITEM=",'$EXTRA'"; fi
BUDGET="report.budget=['experiment=seg_cpu','trainer.max_time=null'$EXTRA_ITEM]"
ONLY_ARG=()  # VARIANTS="'YOLO-EASB'" (comma-separated, quoted row names): only these rows now
if [ -n "${VARIANTS:-}" ]; then ONLY_ARG=("report.only=[$VARIANTS]"); fi
JOBS=${JOBS:-1}
if [ "$JOBS" -gt 1 ] && [ -z "${THREADS:-}" ]; then THREADS=1; fi
THREADS_ARG=()
if [ -n "${THREADS:-}" ]; then THREADS_ARG=("torch_threads=$THREADS" "report.eval.threads=$THREADS"); fi
train_seeds() {  # one process per seed, in order; a run another process holds is skipped
  for seed in ${SEEDS:-0 1}; do
    echo "== $(date -u +%FT%TZ) job $1 seed $seed -> $OUT/runs"
    python -m evaluation report=seg_ablation report_dir="$OUT" "$BUDGET" "report.seeds=[$seed]" "${ONLY_ARG[@]}" \
      "${THREADS_ARG[@]}"
  done
}
pids=()
for job in $(seq 1 "$JOBS"); do
  train_seeds "$job" &
  pids+=($!)
done
status=0
for p in "${pids[@]}"; do wait "$p" || status=1; done
if [ "$status" != 0 ]; then echo "a job failed: see above; the table is rendered from what is scored" >&2; fi
if [ "${AGGREGATE:-1}" = 1 ]; then
  python -m evaluation report=seg_ablation report_dir="$OUT" "$BUDGET"
fi
