#!/usr/bin/env bash
# Issue-10 evidence: one-shot FTFOF against closed-loop refinement on the virtual platform,
# MST-M3F (painted) and MST-Q (glass), seeds 1-3, four variants:
#   single - the paper's single model pair
#   ens    - an ensemble of 3 per target, objectives mean + 1.0 * spread
#   guard  - the single pair with the distance-to-data constraint
#            (max_data_distance_m = 4 mm for MST-M3F, 2 mm for MST-Q)
#   fguard - the single pair with the failure guard (failure_guard = true)
# Reduced study (study.toml: 400 trajectories, H = 32, <= 60 epochs, NSGA-II 100 x 300) so the
# 24 runs fit in about 25 minutes on 2 cores; refine: 3 rounds of 8 candidates.
# Usage: bench/refine/evidence.sh [OUT_DIR]   (then python3 bench/refine/summarise.py OUT_DIR)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
out="${1:-$here/results}"
root="$(cd "$here/../.." && pwd)"
(cd "$root" && cargo build --release -p ftfof-cli)
B="$root/target/release/ftfof"
mkdir -p "$out"
cd "$out"
cp "$here/study.toml" "$here/study-ens.toml" .
for r in mst-m3f mst-q; do
  "$B" profile show "$r" > "$r.toml"
  sed 's/^kappa = 1.0/kappa = 1.0\nfailure_guard = true/' "$r.toml" > "$r-fguard.toml"
done
sed -i 's/^kappa = 1.0/kappa = 1.0\nmax_data_distance_m = 0.004/' mst-m3f.toml
sed -i 's/^kappa = 1.0/kappa = 1.0\nmax_data_distance_m = 0.002/' mst-q.toml
for variant in single ens guard fguard; do
  st=study.toml; [ "$variant" = ens ] && st=study-ens.toml
  for robot in mst-m3f mst-q; do
    prof=$robot
    [ "$variant" = guard ] && prof=$robot.toml
    [ "$variant" = fguard ] && prof=$robot-fguard.toml
    for seed in 1 2 3; do
      d=$variant-$robot-s$seed
      "$B" run --study "$st" --profile "$prof" --seed "$seed" --out "$d" --quiet > "$d.run.log" 2>&1 || echo "run failed: $d (see $d.run.log)"
      "$B" refine --run "$d" --rounds 3 --batch 8 --quiet > "$d.refine.log" 2>&1 || echo "refine failed: $d (see $d.refine.log)"
      echo "done $d $(date +%T)"
    done
  done
done
