#!/usr/bin/env bash
# Issue-17 cost of the third GRU in NSGA-II: `ftfof optimize` over three untrained H = 64
# models, the paper's MST-M3F profile (F_d and F_p only) against the same profile with f_b1
# (F_d, F_p and fb), alternating so that both see the same machine load.
# Usage: bench/body-jitter/cost.sh [OUT_DIR] [GENERATIONS] [REPEATS]   (population 200)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
out="${1:-$here/cost}"
gens="${2:-2000}"
reps="${3:-1}"
root="$(cd "$here/../.." && pwd)"
(cd "$root" && nice -n 10 cargo build --release -p ftfof-cli && nice -n 10 cargo run --release -q -p ftfof-optimize --example untrained_models "$out/m")
B="$root/target/release/ftfof"
cd "$out"
"$B" profile show mst-m3f > paper.toml
sed -E 's/^priority = \["f_s1", /priority = ["f_s1", "f_b1", /' paper.toml > fb.toml
: > cost.txt
for r in $(seq "$reps"); do
  for set in paper fb; do
    t0=$(date +%s.%N)
    "$B" optimize --profile "$set.toml" --models m --pop 200 --gens "$gens" --seed "$r" --quiet --out "o-$set-$r" > "o-$set-$r.log" 2>&1
    t1=$(date +%s.%N)
    echo "$set rep=$r gens=$gens wall_s=$(echo "$t1 - $t0" | bc)" | tee -a cost.txt
  done
done
