#!/usr/bin/env bash
# Side-by-side performance and quality comparison of ftfof (Rust) with the Python stack a
# researcher following the FTFOF paper would use (pymoo 0.6.2 NSGA-II + torch.nn.GRU, a PyTorch
# training loop with reference-style DILATE). Not part of CI; see PERFORMANCE.md.
#
# usage: bench/compare/run.sh [ROUNDS]          (default 3 rounds, ours and theirs alternately)
# environment: GENS (2000), POP (200), EPOCHS (timed training epochs per round, 6),
#              THREADS (2: torch.set_num_threads and our --threads), N (trajectories, 1000),
#              MODEL_EPOCHS (epochs of the H = 64 pair both optimisers use, 30), SKIP_INSTALL=1
#
# What it does:
#   1. a virtual environment in bench/compare/.venv with torch, pymoo, numba, safetensors from
#      PyPI. PyPI's Linux x86_64 torch wheel (2.15.0 for Python 3.11: 540 MB) is the CUDA build,
#      and `import torch` fails without its cuda-toolkit / nvidia-* dependencies (tried:
#      `pip install --no-deps torch` -> "libcudart.so.13: cannot open shared object file").
#      CPU-only wheels are published only on PyTorch's own package index, which this machine
#      cannot reach, so the full CUDA build is installed: about 5.8 GB in .venv. It runs on the
#      CPU (MKL/oneDNN kernels); no GPU is needed. Where PyTorch's index is reachable,
#      `pip install torch --index-url <PyTorch's CPU index>` needs about 1 GB instead.
#   2. release builds of `ftfof` and of the helper examples;
#   3. a data set (1000 climbable trajectories on the virtual platform) and a trained H = 64 pair;
#   4. checks that the Python FTFOF problem equals ours on 502 rows;
#   5. per round, alternately: our NSGA-II (example nsga2_timed: the library `ftfof optimize`
#      runs, without its hypervolume history and checkpoints) and pymoo's, pop x gens, same
#      models, same seed; our training epochs and PyTorch's on the same arrays and split;
#   6. batched GRU inference (ours vs torch), the GEMM roofline, hypervolumes of the fronts,
#      validation metrics of both trained models; prints a summary (summarise.py).
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
ROUNDS="${1:-3}"
GENS="${GENS:-2000}"
POP="${POP:-200}"
EPOCHS="${EPOCHS:-6}"
THREADS="${THREADS:-2}"
N="${N:-1000}"
MODEL_EPOCHS="${MODEL_EPOCHS:-30}"
RES="$HERE/results/$(date -u +%Y%m%dT%H%M%SZ)"
mkdir -p "$RES"
PY="$HERE/.venv/bin/python"
FTFOF="$ROOT/target/release/ftfof"
EX="$ROOT/target/release/examples"

# The machine notes set OPENBLAS_CORETYPE/OPENBLAS_L2_SIZE for old OpenBLAS builds; they slow a
# current numpy, so they are unset for the Python side of this comparison only.
unset OPENBLAS_CORETYPE OPENBLAS_L2_SIZE
export OMP_NUM_THREADS="$THREADS" MKL_NUM_THREADS="$THREADS"

# merge JSON1 JSON2: one JSON object with the keys of both.
merge() { python3 -c 'import json, sys; d = json.loads(sys.argv[2]); d.update(json.loads(sys.argv[1])); print(json.dumps(d))' "$1" "$2"; }
# elapsed T0 T1: seconds between two `date +%s.%N` stamps.
elapsed() { python3 -c 'import sys; print(float(sys.argv[2]) - float(sys.argv[1]))' "$1" "$2"; }

echo "== 1. virtual environment"
if [ "${SKIP_INSTALL:-0}" != 1 ]; then
  [ -x "$PY" ] || python3 -m venv "$HERE/.venv"
  "$PY" -m pip install -q --upgrade pip
  "$PY" -m pip install -q torch pymoo==0.6.2 numba safetensors numpy
fi
"$PY" - <<'EOF' | tee "$RES/threads.txt"
import os, torch, numpy, pymoo, numba
print(f"torch {torch.__version__}  numpy {numpy.__version__}  pymoo {pymoo.__version__}  numba {numba.__version__}")
print(f"torch.get_num_threads() = {torch.get_num_threads()}, interop = {torch.get_num_interop_threads()}")
for v in ["OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE"]:
    print(f"{v} = {os.environ.get(v, '(unset)')}")
print("torch parallel backend:", torch.__config__.parallel_info().splitlines()[0:3])
EOF
echo "ours: ftfof optimize --threads $THREADS (GRU forward split over $THREADS std threads); ftfof train --threads $THREADS (DILATE over samples; GRU BPTT on 1 thread)" | tee -a "$RES/threads.txt"
nproc | sed 's/^/cores: /' | tee -a "$RES/threads.txt"

echo "== 2. release builds"
(cd "$ROOT" && cargo build --release -q -p ftfof-cli --bin ftfof --example export_training_set \
  && cargo build --release -q -p ftfof-optimize --example evaluate_rows --example nsga2_timed \
  && cargo build --release -q -p ftfof-model --example gemm_roofline)

echo "== 3. data set ($N trajectories) and the H = 64 model pair (ours, $MODEL_EPOCHS epochs)"
"$FTFOF" sample --n "$N" --seed 1 --out "$RES/sample" > /dev/null
"$FTFOF" acquire --set "$RES/sample/trajectories.csv" --out "$RES/data" --quiet > /dev/null
"$EX/export_training_set" "$RES/data" "$RES/npy"
"$FTFOF" train --data "$RES/data" --out "$RES/models" --hidden 64 --epochs "$MODEL_EPOCHS" --patience 1000 --quiet > /dev/null

echo "== 4. the Python problem is ours"
"$PY" "$HERE/check_problem.py" write "$RES/check_x.csv"
"$EX/evaluate_rows" "$RES/models" "$RES/check_x.csv" "$RES/check_rust.csv" > /dev/null
(cd "$HERE" && "$PY" check_problem.py compare "$RES/models" "$RES/check_x.csv" "$RES/check_rust.csv") | tee "$RES/check_problem.txt"

echo "== 5. alternating rounds: NSGA-II $POP x $GENS and $EPOCHS training epochs"
for r in $(seq 1 "$ROUNDS"); do
  echo "-- round $r"
  # Process wall time (start-up, model loading and writing the front included) and the
  # in-process split into evaluation and optimizer overhead, for both implementations.
  t0=$(date +%s.%N)
  out=$("$EX/nsga2_timed" "$RES/models" "$RES/ours_opt_$r" "$POP" "$GENS" "$r" "$THREADS")
  t1=$(date +%s.%N)
  merge "$out" "{\"round\": $r, \"impl\": \"ours\", \"process_wall_s\": $(elapsed "$t0" "$t1")}" >> "$RES/optimize_times.jsonl"
  t0=$(date +%s.%N)
  out=$(cd "$HERE" && "$PY" nsga2_pymoo.py "$RES/models" "$RES/pymoo_opt_$r" --pop "$POP" --gen "$GENS" \
    --seed "$r" --threads "$THREADS")
  t1=$(date +%s.%N)
  merge "$out" "{\"round\": $r, \"impl\": \"pymoo\", \"process_wall_s\": $(elapsed "$t0" "$t1")}" >> "$RES/optimize_times.jsonl"
  tail -2 "$RES/optimize_times.jsonl"
  for loss in dilate mse; do
    # loss.csv carries no wall times (outputs are deterministic), so ours is timed from outside:
    # the process with 1 epoch and with EPOCHS + 1 epochs; the difference / EPOCHS is one epoch.
    t0=$(date +%s.%N)
    "$FTFOF" train --data "$RES/data" --out "$RES/ours_train1_${loss}_$r" --target detachment --loss "$loss" \
      --hidden 64 --epochs 1 --patience 1000 --threads "$THREADS" --seed "$r" --quiet > /dev/null
    t1=$(date +%s.%N)
    "$FTFOF" train --data "$RES/data" --out "$RES/ours_train_${loss}_$r" --target detachment --loss "$loss" \
      --hidden 64 --epochs "$((EPOCHS + 1))" --patience 1000 --threads "$THREADS" --seed "$r" --quiet > /dev/null
    t2=$(date +%s.%N)
    python3 -c 'import json, sys; a, b, c, e = map(float, sys.argv[1:5]); print(json.dumps({"round": int(sys.argv[5]), "loss": sys.argv[6], "epoch_s": ((c - b) - (b - a)) / e}))' \
      "$t0" "$t1" "$t2" "$EPOCHS" "$r" "$loss" >> "$RES/ours_epoch_times.jsonl"
    (cd "$HERE" && "$PY" train_torch.py "$RES/npy" fd "$RES/torch_train_${loss}_$r" --loss "$loss" \
      --hidden 64 --epochs "$((EPOCHS + 1))" --patience 1000 --threads "$THREADS" --seed "$r") > /dev/null
  done
done

echo "== 6. inference, roofline, quality"
"$EX/gemm_roofline" | tee "$RES/gemm_roofline.md"
for t in 1 2; do
  (cd "$HERE" && OMP_NUM_THREADS=$t MKL_NUM_THREADS=$t "$PY" gru_forward.py --threads "$t" \
    --cases 1x64x100,32x64x100,200x32x100,200x64x100,200x128x100,1000x64x100,200x64x200) >> "$RES/torch_forward.jsonl"
done
cat "$RES/torch_forward.jsonl"
for r in $(seq 1 "$ROUNDS"); do
  (cd "$HERE" && "$PY" hypervolume.py "$RES/models" "ours=$RES/ours_opt_$r/pareto.csv" "pymoo=$RES/pymoo_opt_$r/pareto.csv") \
    | sed "s/^{/{\"round\": $r, /" >> "$RES/hypervolume.jsonl"
done
cat "$RES/hypervolume.jsonl"
args=()
for r in $(seq 1 "$ROUNDS"); do
  for loss in dilate mse; do
    args+=("ours_${loss}_$r=$RES/ours_train_${loss}_$r" "torch_${loss}_$r=$RES/torch_train_${loss}_$r")
  done
done
(cd "$HERE" && "$PY" eval_models.py "$RES/npy" "${args[@]}") > "$RES/val_metrics.jsonl"
"$PY" "$HERE/summarise.py" "$RES" | tee "$RES/summary.md"
echo "results in $RES"
