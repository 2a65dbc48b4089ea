#!/usr/bin/env bash
# The fidelity table of docs/fidelity.md (issue 15): the paper, public and diverse pipelines on one recording,
# each over several h_psi training seeds, then the table (mean ± sd over seeds, each seed's value).
#
#   usage: experiments/fidelity.sh RECORDING OUT [--set stage.key=value ...]
#
# SEEDS (default "0 1 2") picks the seeds, PIPELINES (default "paper public diverse") the rows.
# `diverse` differs from `paper` only from sample on, so its runs start from copies of the paper
# runs' stages up to filter (the same h_psi and verdicts; the gain is the selection's alone).
# Extra arguments go to every `generate` (e.g. the shortened h_psi schedule of docs/fidelity.md). Training
# runs on one thread (OMP_NUM_THREADS=1), the only setting under which a seed's model is the same
# bytes every time on one machine. Every step is a resumable, fingerprinted command: re-running
# the script after an interruption redoes only what did not finish.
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
WORKERS=${WORKERS:-1}
SEEDS=${SEEDS:-0 1 2}
PIPELINES=${PIPELINES:-paper public diverse}
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
HERE=$(cd "$(dirname "$0")" && pwd)
source "$HERE/common.sh"

generate() {  # generate RUN PIPELINE SEED [--set ...]
  local run=$1 pipeline=$2 seed=$3
  shift 3
  "$CLI" generate "$RECORDING" --run "$run" --pipeline "$pipeline" --workers "$WORKERS" --set "hallucinate.seed=$seed" "$@"
}

for seed in $SEEDS; do
  for pipeline in $PIPELINES; do
    run=$OUT/runs/$pipeline-s$seed
    if [ "$pipeline" = diverse ]; then
      paper=$OUT/runs/paper-s$seed
      generate "$paper" paper "$seed" "$@"
      copy_through_filter "$paper" "$run"
    fi
    generate "$run" "$pipeline" "$seed" "$@"
  done
done
"$PYTHON" "$HERE/fidelity_table.py" "$OUT/runs" | tee "$OUT/table.md"
echo "done: $OUT/table.md"
