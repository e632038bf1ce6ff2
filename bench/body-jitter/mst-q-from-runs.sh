#!/usr/bin/env bash
# Issue-17 evidence for MST-Q on the calibrated foot, reusing default-size runs of the paper's
# objective set: (a) is each run's own pick; (b) trains fb on the run's data into a copy of its
# models folder (F_d, F_p, the guards unchanged), optimises with f_b1 after f_s1 and compares.
# Usage: bench/body-jitter/mst-q-from-runs.sh RUNS_DIR   (RUNS_DIR/q-sS from `ftfof run
#   --profile mst-q --seed S --out RUNS_DIR/q-sS`, S = 1 2 3); writes RUNS_DIR/fbq-sS.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
runs="$(cd "$1" && pwd)"
(cd "$root" && nice -n 10 cargo build --release -q -p ftfof-cli)
B="$root/target/release/ftfof"
"$B" profile show mst-q | sed -E 's/^priority = \["f_s1", /priority = ["f_s1", "f_b1", /' > "$runs/mst-q-fb.toml"
grep -q '"f_b1"' "$runs/mst-q-fb.toml"
for s in ${SEEDS:-1 2 3}; do
  d="$runs/fbq-s$s"; rm -rf "$d"; mkdir -p "$d"; cp -r "$runs/q-s$s/models" "$d/models"
  "$B" train --data "$runs/q-s$s/data" --target body --profile "$runs/mst-q-fb.toml" --seed "$s" --threads 2 --out "$d/models" --quiet
  "$B" optimize --profile "$runs/mst-q-fb.toml" --models "$d/models" --out "$d/optimize" --seed "$s" --threads 2 --quiet
  "$B" compare --profile mst-q --surface glass --trajectory "$d/optimize/selected.trajectory.json" --seed "$s" --out "$d/compare" --quiet --force
done
