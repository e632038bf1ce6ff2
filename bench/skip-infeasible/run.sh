#!/usr/bin/env bash
# Before/after of skipping the force models for rows that break a constraint: `ftfof optimize`
# (the paper's 200 × 2000 NSGA-II, two threads) on one trained models folder, alternating two
# binaries; wall and CPU seconds per run, and the outputs compared byte for byte.
#
#   bench/skip-infeasible/run.sh BEFORE_BIN AFTER_BIN MODELS_DIR [ROUNDS] [OUT]
#
# BEFORE_BIN is a build without the skip (e.g. commit 9ff8bd8), AFTER_BIN one with it; MODELS_DIR
# a `models/` folder of a default `ftfof run` of MST-M3F.
set -euo pipefail
before=$1 after=$2 models=$3 rounds=${4:-3} out=${5:-/tmp/skip-infeasible}
rm -rf "$out" && mkdir -p "$out"
echo "round,binary,wall_s,cpu_s" > "$out/times.csv"
for r in $(seq 1 "$rounds"); do
  for which in before after; do
    bin=$before; [ "$which" = after ] && bin=$after
    dir="$out/$which-$r"
    /usr/bin/time -o "$dir.time" -f "%e %U %S" "$bin" optimize --profile mst-m3f \
      --models "$models" --out "$dir" --threads 2 --quiet > "$dir.log" 2>&1
    read -r wall user sys < "$dir.time"
    echo "$r,$which,$wall,$(echo "$user + $sys" | bc)" >> "$out/times.csv"
  done
  for f in pareto.csv selected.json selected.trajectory.json history.csv optimize.json; do
    cmp -s "$out/before-$r/$f" "$out/after-$r/$f" || echo "round $r: $f differs"
  done
done
cat "$out/times.csv"
grep -h "skipped for" "$out"/after-*.log | head -1 || true
