#!/usr/bin/env bash
# Issue-24 evidence: the one-shot pick against the best measured trajectory after 3 rounds of
# `ftfof refine`, MST-M3F (painted, the paper's single model pair) and MST-Q (glass, with the
# failure guard, since without it the MST-Q refinements stop when no candidate detaches), seeds
# 1-3, on the reduced study of study.toml (400 trajectories, H = 32, <= 60 epochs, NSGA-II
# 100 x 300); refine: 3 rounds of 8 candidates.
# Usage: bench/refine/best.sh [OUT_DIR]   (then python3 bench/refine/summarise_best.py OUT_DIR)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
out="${1:-$here/results-best}"
root="$(cd "$here/../.." && pwd)"
(cd "$root" && cargo build --release -p ftfof-cli)
B="${FTFOF_BIN:-$root/target/release/ftfof}"
mkdir -p "$out"
cd "$out"
cp "$here/study.toml" .
"$B" profile show mst-q | sed 's/^kappa = 1.0/kappa = 1.0\nfailure_guard = true/' > mst-q-fguard.toml
for robot in mst-m3f mst-q; do
  prof=$robot
  [ "$robot" = mst-q ] && prof=mst-q-fguard.toml
  for seed in 1 2 3; do
    d=$robot-s$seed
    "$B" run --study study.toml --profile "$prof" --seed "$seed" --out "$d" --quiet > "$d.run.log" 2>&1 || echo "run failed: $d (see $d.run.log)"
    "$B" refine --run "$d" --rounds 3 --batch 8 --quiet > "$d.refine.log" 2>&1 || echo "refine failed: $d (see $d.refine.log)"
    echo "done $d $(date +%T)"
  done
done
