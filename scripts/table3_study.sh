#!/usr/bin/env bash
# Table 3's study (IAFFGA / AFFGA / GR-ConvNet x seeds 0, 1 at report.study.budget) trained in pieces into the
# paper report's grasp folder, one process per run, IAFFGA and AFFGA first. Resumable: a scored run is skipped,
# a killed one resumes from its last.ckpt, and a run another live process trains is skipped. Then
# `python -m evaluation report=paper` (or this script's last call) renders the table.      nohup scripts/table3_study.sh > outputs/table3.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL=${MUJOCO_GL:-egl}
OUT=${OUT:-reports/paper/grasp}
# the paper's comparison first (IAFFGA vs AFFGA, both seeds: ~50 min a run at 2 threads on a Zen 5 host), then the
# outside comparator GR-ConvNet (full-resolution maps: ~21 steps a minute, ~4 h a run). Two copies can share the
# 2 cores, a run each at one thread: RUNS=grconvnet:0 THREADS=1 AGGREGATE=0 scripts/table3_study.sh & (and :1)
THREADS_ARG=()
if [ -n "${THREADS:-}" ]; then THREADS_ARG=("torch_threads=$THREADS"); fi
for run in ${RUNS:-iaffga:0 affga:0 iaffga:1 affga:1 grconvnet:0 grconvnet:1}; do
  model=${run%:*} seed=${run#*:}
  echo "== $(date -u +%FT%TZ) $model seed $seed -> $OUT/runs/${model}_s${seed}"
  python -m evaluation report=grasp report_dir="$OUT" report.study.enabled=true report.speed_configs=null \
    "report.study.models=[$model]" "report.study.seeds=[$seed]" "${THREADS_ARG[@]}"
done
if [ "${AGGREGATE:-1}" = 1 ]; then
  python -m evaluation report=grasp report_dir="$OUT" report.study.enabled=true report.speed_configs=null
fi
