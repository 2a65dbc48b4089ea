#!/usr/bin/env bash
# LfH-CP against its baseline Dyna-LfLH on one recording (issue 25, docs/fidelity.md "LfH-CP against
# Dyna-LfLH"): the paper's two claims, Table II's coverage and the closed-loop success.
#
# The paper and dyna-lflh pipelines on RECORDING, once per h_psi seed (SEEDS, default "0"; SEEDS="0 1 2"
# for three); a planner trained on each dataset with one schedule (planner-cpu) once per training seed
# (TRAINING_SEEDS, default "0 1 2"); every planner and the baselines (straight, dwa, oracle,
# oracle-sensed) in ONE evaluate on the same 60 dynabarn-like worlds x 2 trials, so the planners that
# differ only by training seed are one row (summary.json seed_groups); then the tables
# (experiments/compare_table.py) in OUT/table.md, and the first seed's two datasets compared by
# `coverage --against` (OUT/coverage.html: both curves against the sequences scored).
#
#   usage: experiments/compare.sh RECORDING OUT [--set stage.key=value ...]
#
# Extra arguments go to both pipelines' `generate` (e.g. a shorter h_psi schedule). h_psi trains on one
# thread (OMP_NUM_THREADS=1), the only setting under which a seed's model is the same bytes every time
# on one machine. Every step is a resumable, fingerprinted command: re-running the script after an
# interruption redoes only what did not finish (a finished planner resumes from its last checkpoint
# and is tested again).
set -euo pipefail
if [ $# -lt 2 ]; then
  echo "usage: $0 RECORDING OUT [--set stage.key=value ...]" >&2
  exit 2
fi
RECORDING=$1
OUT=$2
shift 2
CLI=${LFHCP_DATA:-lfhcp-data}
PYTHON=${PYTHON:-python}
WORKERS=${WORKERS:-2}
SEEDS=${SEEDS:-0}
TRAINING_SEEDS=${TRAINING_SEEDS:-0 1 2}
PIPELINES="paper dyna-lflh"
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
HERE=$(cd "$(dirname "$0")" && pwd)

planners=()
for seed in $SEEDS; do
  for pipeline in $PIPELINES; do
    run=$OUT/runs/$pipeline-h$seed
    "$CLI" generate "$RECORDING" --run "$run" --pipeline "$pipeline" --workers "$WORKERS" --set "hallucinate.seed=$seed" "$@"
    for training in $TRAINING_SEEDS; do
      planner=$OUT/planners/$pipeline-h$seed-t$training
      "$CLI" train-planner --run "$run" --out "$planner" --pipeline planner-cpu --set "planner.seed=$training"
      planners+=("$planner")
    done
  done
done

"$CLI" evaluate "${planners[@]}" straight dwa oracle oracle-sensed --worlds dynabarn-like --trials 2 \
  --workers "$WORKERS" --out "$OUT/evaluation"
# The first h_psi seed's two datasets side by side: Table II's subsets and both curves against the
# sequences scored (one figure, OUT/coverage.html).
first=${SEEDS%% *}
"$CLI" coverage "$OUT/runs/paper-h$first/render" --against "$OUT/runs/dyna-lflh-h$first/render" \
  --workers "$WORKERS" --report "$OUT/coverage.html" > "$OUT/coverage.txt"
"$PYTHON" "$HERE/compare_table.py" "$OUT" --base "$PWD" | tee "$OUT/table.md"
echo "done: $OUT/table.md, $OUT/coverage.html, $OUT/evaluation/page.html"
