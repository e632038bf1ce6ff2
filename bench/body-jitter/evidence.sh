#!/usr/bin/env bash
# Issue-17 evidence: does the body-jitter objective f_b1 make the RHS pick beat the polynomial in
# whole-trial body jitter, and what does it cost in F_d?
#
# Per robot (MST-M3F painted, MST-Q glass: the profiles' default surfaces) and seed:
#   (b) `ftfof run` with the profile's priority plus f_b1 right after f_s1 (trains F_d, F_p and
#       fb; optimises; compares the pick with the baselines on the platform);
#   (a) the paper's objective set on the same models: `ftfof optimize` with the built-in profile
#       on (b)'s models folder and `ftfof compare`, with the run's settings and seed. F_d and F_p
#       are trained first and identically in both (same data, seed and configuration; fb is
#       trained after them), so (a) is exactly the paper's study without retraining.
# Usage: bench/body-jitter/evidence.sh [OUT_DIR] [STUDY]
#   STUDY: study-default.toml (the paper's sizes, default) or study-reduced.toml
#   SEEDS / ROBOTS environment variables override "1 2 3" / "mst-m3f mst-q".
# Then: python3 bench/body-jitter/summarise.py OUT_DIR > bench/body-jitter/RESULTS.md
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
out="${1:-$here/results}"
study="${2:-study-default.toml}"
seeds="${SEEDS:-1 2 3}"
robots="${ROBOTS:-mst-m3f mst-q}"
root="$(cd "$here/../.." && pwd)"
(cd "$root" && nice -n 10 cargo build --release -p ftfof-cli)
B="$root/target/release/ftfof"
mkdir -p "$out"
cd "$out"
cp "$here/$study" study.toml
# The optimiser sizes of the study file, for the paper's set (a).
pop=$(python3 -c "import tomllib;print(tomllib.load(open('study.toml','rb')).get('optimize',{}).get('population',200))")
gens=$(python3 -c "import tomllib;print(tomllib.load(open('study.toml','rb')).get('optimize',{}).get('generations',2000))")
for robot in $robots; do
  "$B" profile show "$robot" > "$robot-paper.toml"
  # (b): f_b1 right after f_s1.
  sed -E 's/^priority = \["f_s1", /priority = ["f_s1", "f_b1", /' "$robot-paper.toml" > "$robot-fb.toml"
  grep -q '"f_b1"' "$robot-fb.toml" || { echo "could not add f_b1 to $robot's priority"; exit 1; }
  surface=painted; [ "$robot" = mst-q ] && surface=glass
  for seed in $seeds; do
    d=$robot-s$seed
    t0=$(date +%s)
    "$B" run --study study.toml --profile "$robot-fb.toml" --seed "$seed" --out "$d-fb" --quiet > "$d-fb.run.log" 2>&1 || echo "run failed: $d-fb (see $d-fb.run.log)"
    t1=$(date +%s)
    mkdir -p "$d-paper"
    "$B" optimize --profile "$robot" --models "$d-fb/models" --out "$d-paper/optimize" \
      --pop "$pop" --gens "$gens" --seed "$seed" --threads 2 --quiet > "$d-paper.optimize.log" 2>&1 || echo "optimize failed: $d-paper"
    "$B" compare --profile "$robot" --trajectory "$d-paper/optimize/selected.trajectory.json" \
      --surface "$surface" --seed "$seed" --out "$d-paper/compare" --force > "$d-paper.compare.log" 2>&1 || echo "compare failed: $d-paper"
    t2=$(date +%s)
    echo "$d fb_run_s=$((t1 - t0)) paper_optimize_compare_s=$((t2 - t1))" >> times.txt
    echo "done $d $(date +%T)"
  done
done
