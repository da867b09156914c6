#!/usr/bin/env bash
# Table 3's study (IAFFGA / AFFGA / GR-ConvNet x seeds 0, 1 at report.study.budget) trained in pieces into the
# paper report's grasp folder, one process per run, seed 0 of every model first. Resumable: a scored run is
# skipped, a killed one resumes from its last.ckpt. Then `python -m evaluation report=paper` (or this script's
# last call) renders the table.      nohup scripts/table3_study.sh > outputs/table3.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL=${MUJOCO_GL:-egl}
OUT=${OUT:-reports/paper/grasp}
for seed in 0 1; do
  for model in iaffga affga grconvnet; do
    echo "== $(date -u +%FT%TZ) $model seed $seed -> $OUT/runs/${model}_s${seed}"
    python -m evaluation report=grasp report_dir="$OUT" report.study.enabled=true report.speed_configs=null \
      "report.study.models=[$model]" "report.study.seeds=[$seed]"
  done
done
python -m evaluation report=grasp report_dir="$OUT" report.study.enabled=true report.speed_configs=null
