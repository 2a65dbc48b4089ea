#!/usr/bin/env bash
# Does diversity, as DCS measures it, buy closed-loop success? (issue 17, docs/evaluation.md "Does diversity buy
# closed-loop success?")
#
# From one recording: the paper pipeline's dataset, the same run with S2 = 1 (low diversity) and the
# same run with coverage-guided sampling (the `diverse` selection); a planner trained on each with
# one schedule (planner-cpu); all three and the two baselines evaluated on the same DynaBARN-like
# worlds. The three datasets share ingest .. filter (one h_psi training), so only sample onwards
# differs between them.
#
#   usage: experiments/diversity.sh RECORDING OUT [--set stage.key=value ...]
#
# Extra arguments go to every `generate` (e.g. a shorter h_psi schedule: docs/evaluation.md gives the one
# its table used). Every step is a resumable, fingerprinted command: re-running the script after an
# interruption redoes only what did not finish.
set -euo pipefail
if [ $# -lt 2 ]; then
  echo "usage: $0 RECORDING OUT [--set stage.key=value ...]" >&2
  exit 2
fi
RECORDING=$1
OUT=$2
shift 2
CLI=${LFHCP_DATA:-lfhcp-data}
WORKERS=${WORKERS:-2}
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
source "$(dirname "$0")/common.sh"

paper=$OUT/runs/paper
"$CLI" generate "$RECORDING" --run "$paper" --pipeline paper --workers "$WORKERS" "$@"

# The variants start from copies of the paper run's stages up to filter (one h_psi for all three).
variant() {
  local run=$OUT/runs/$1
  shift
  copy_through_filter "$paper" "$run"
  "$CLI" generate "$RECORDING" --run "$run" --pipeline paper --workers "$WORKERS" "$@"
}
variant s2-one "$@" --set sample.samples_per_window=1
variant diverse "$@" --set sample.selection=coverage --set sample.pool_factor=4

planners=()
for name in paper s2-one diverse; do
  "$CLI" train-planner --run "$OUT/runs/$name" --out "$OUT/planners/$name" --pipeline planner-cpu
  planners+=("$OUT/planners/$name")
done

"$CLI" evaluate "${planners[@]}" straight dwa --worlds dynabarn-like --trials 2 --workers "$WORKERS" --out "$OUT/evaluation"
for name in paper s2-one diverse; do
  "$CLI" coverage --run "$OUT/runs/$name" --json > "$OUT/coverage-$name.json"
done
echo "done: $OUT/evaluation/summary.json, $OUT/evaluation/page.html, $OUT/coverage-*.json"
