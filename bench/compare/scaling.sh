#!/usr/bin/env bash
# Scaling of both NSGA-II set-ups with population and generations, on the models of a
# bench/compare/run.sh result folder. Run after run.sh (it needs the venv and the builds).
#
# usage: bench/compare/scaling.sh RESULTS_DIR
# Appends one JSON line per run to RESULTS_DIR/scaling.jsonl (ours, then pymoo, alternately).
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
RES="$(cd "$1" && pwd)"
PY="$HERE/.venv/bin/python"
EX="$ROOT/target/release/examples"
unset OPENBLAS_CORETYPE OPENBLAS_L2_SIZE
export OMP_NUM_THREADS=2 MKL_NUM_THREADS=2
merge() { python3 -c 'import json, sys; d = json.loads(sys.argv[2]); d.update(json.loads(sys.argv[1])); print(json.dumps(d))' "$1" "$2"; }
for pg in 100:200 200:200 400:200 200:100 200:400; do
  pop=${pg%:*}; gens=${pg#*:}
  out=$("$EX/nsga2_timed" "$RES/models" "$RES/scale_ours_${pop}_$gens" "$pop" "$gens" 1 2)
  merge "$out" '{"impl": "ours"}' | tee -a "$RES/scaling.jsonl"
  out=$(cd "$HERE" && "$PY" nsga2_pymoo.py "$RES/models" "$RES/scale_pymoo_${pop}_$gens" --pop "$pop" --gen "$gens" --seed 1 --threads 2)
  merge "$out" '{"impl": "pymoo"}' | tee -a "$RES/scaling.jsonl"
done
