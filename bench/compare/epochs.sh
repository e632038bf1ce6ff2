#!/usr/bin/env bash
# Training epochs only, ours and PyTorch's alternately, on the arrays of an earlier run.sh run:
# the DILATE and MSE epoch of the F_d model (H = 64, batch 32, same split), ROUNDS times, then the
# medians, spreads and ratios (epochs_summary.py). Much shorter than run.sh (no NSGA-II), so it can
# be repeated several times on a machine that other work shares.
#
#   bench/compare/epochs.sh RESULTS [ROUNDS]     (RESULTS: a bench/compare/results/<run> folder)
#
# environment: EPOCHS (timed torch epochs per process, 4), OURS_EPOCHS (timed epochs of ours, 20),
# THREADS (2), FTFOF (our binary, target/release/ftfof), PY (bench/compare/.venv/bin/python).
# Ours: (wall of OURS_EPOCHS + 1 epochs − wall of 1 epoch) / OURS_EPOCHS of `ftfof train`, from
# outside the process (loss.csv has no wall times). Our epoch is now short against the process
# start-up (reading the 1000-trajectory CSV data set), so a few epochs left the start-up's noise
# in the difference (4 epochs gave 0.05 s for a 0.25 s epoch under load); 20 average it out.
# Torch: median per-epoch wall time after the first (numba compiles in the first).
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
RES="$(cd "$1" && pwd)"
ROUNDS="${2:-3}"
EPOCHS="${EPOCHS:-4}"
OURS_EPOCHS="${OURS_EPOCHS:-20}"
THREADS="${THREADS:-2}"
FTFOF="${FTFOF:-$ROOT/target/release/ftfof}"
PY="${PY:-$HERE/.venv/bin/python}"
export OMP_NUM_THREADS="$THREADS" MKL_NUM_THREADS="$THREADS"
OUT="$RES/epochs-$(date -u +%Y%m%dT%H%M%SZ)"
mkdir -p "$OUT"
echo "threads $THREADS, epochs ours $OURS_EPOCHS / torch $EPOCHS, rounds $ROUNDS, $(nproc) cores; results in $OUT"
for r in $(seq 1 "$ROUNDS"); do
  for loss in dilate mse; do
    load=$(cut -d' ' -f1 /proc/loadavg)
    t0=$(date +%s.%N)
    "$FTFOF" train --data "$RES/data" --out "$OUT/ours1_${loss}_$r" --target detachment --loss "$loss" \
      --hidden 64 --epochs 1 --patience 1000 --threads "$THREADS" --seed "$r" --quiet > /dev/null
    t1=$(date +%s.%N)
    "$FTFOF" train --data "$RES/data" --out "$OUT/ours_${loss}_$r" --target detachment --loss "$loss" \
      --hidden 64 --epochs "$((OURS_EPOCHS + 1))" --patience 1000 --threads "$THREADS" --seed "$r" --quiet > /dev/null
    t2=$(date +%s.%N)
    torch=$(cd "$HERE" && "$PY" train_torch.py "$RES/npy" fd "$OUT/torch_${loss}_$r" --loss "$loss" \
      --hidden 64 --epochs "$((EPOCHS + 1))" --patience 1000 --threads "$THREADS" --seed "$r")
    python3 -c 'import json, sys; a, b, c, e = map(float, sys.argv[1:5]); t = json.loads(sys.argv[8]); print(json.dumps({"round": int(sys.argv[5]), "loss": sys.argv[6], "load": float(sys.argv[7]), "ours_epoch_s": ((c - b) - (b - a)) / e, "torch_epoch_s": t["median_epoch_s"]}))' \
      "$t0" "$t1" "$t2" "$OURS_EPOCHS" "$r" "$loss" "$load" "$torch" | tee -a "$OUT/epochs.jsonl"
  done
done
python3 "$HERE/epochs_summary.py" "$OUT/epochs.jsonl" | tee "$OUT/summary.md"
