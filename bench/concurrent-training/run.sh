#!/usr/bin/env bash
# Before/after of training the study's models concurrently: the train stage of `ftfof run`
# (DILATE F_d + F_p, then the MSE pair) on the default 1000-trajectory MST-M3F data set with a
# fixed number of epochs, alternating two binaries; the stage's wall time from the manifest, and
# the models compared byte for byte.
#
#   bench/concurrent-training/run.sh BEFORE_BIN AFTER_BIN [ROUNDS] [EPOCHS] [OUT]
set -euo pipefail
before=$1 after=$2 rounds=${3:-2} epochs=${4:-40} out=${5:-/tmp/concurrent-training}
rm -rf "$out" && mkdir -p "$out"
# Early stopping off (patience = epochs) so that both binaries do the same work.
printf '[train]\nepochs = %s\npatience = %s\n[optimize]\npopulation = 8\ngenerations = 2\n' \
  "$epochs" "$epochs" > "$out/study.toml"
echo "round,binary,train_wall_s" > "$out/times.csv"
for r in $(seq 1 "$rounds"); do
  for which in before after; do
    bin=$before; [ "$which" = after ] && bin=$after
    dir="$out/$which-$r"
    "$bin" run --study "$out/study.toml" --out "$dir" --quiet > "$dir.log" 2>&1 || true
    t=$(python3 -c "import json,sys; m=json.load(open('$dir/manifest.json')); print([s['wall_time_s'] for s in m['stages'] if s['name']=='train'][0])")
    echo "$r,$which,$t" >> "$out/times.csv"
  done
  for f in models/fd.safetensors models/fp.safetensors models-mse/fd.safetensors models-mse/fp.safetensors; do
    cmp -s "$out/before-$r/$f" "$out/after-$r/$f" || echo "round $r: $f differs"
  done
done
cat "$out/times.csv"
