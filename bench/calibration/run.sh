#!/usr/bin/env bash
# Issue 16: how far the virtual platform's structure can be fitted to the paper's Table 2, and the
# MST-Q foot calibration. Regenerates the raw outputs behind RESULTS.md (a few minutes on 2 cores).
#   bench/calibration/run.sh [OUT]      (default OUT: target/bench-calibration)
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-target/bench-calibration}
mkdir -p "$out"
cargo build --release -q -p ftfof-cli -p ftfof-platform --example table2
ftfof=target/release/ftfof
t2=target/release/examples/table2
here=bench/calibration

echo "== the paper's Table 2 trajectories on today's presets (T = 1 s, lift 64 mm)" | tee "$out/table2.txt"
$t2 | tee -a "$out/table2.txt"
echo "== sensitivity to the assumed lift and duration" | tee -a "$out/table2.txt"
for h in 0.03 0.04 0.05 0.064 0.08; do
  for T in 0.6 1.0 1.5; do
    $t2 --lift $h --duration $T | awk -v h=$h -v T=$T 'NR>=3 && NR<=5 {printf "%s Fd %.2f jit %.0f snap %.2f | ", $1,$2,$4,$7} END{print "H",h,"T",T}'
  done
done | tee -a "$out/table2.txt"

fit() { # name targets free
  $ftfof calibrate --profile mst-m3f --targets "$here/$2" --surface painted --free "$3" \
    --starts 6 --max-evals 400 --seed 1 --out "$out/$1" --quiet --force | tee "$out/$1.log"
}
fit all-8 table2.csv "surface.g0_npm=15..120,foot.rate_exponent,foot.beta_theta,foot.mode_mix=0..10,foot.m_leg_kg=0.02..1.0,body.modal_mass_kg=0.003..0.2,body.natural_frequency_hz,body.damping_ratio"
fit no-cycloid t2nocyc.csv "surface.g0_npm=15..120,foot.rate_exponent,foot.beta_theta,foot.mode_mix=0..10,foot.a0_m,foot.m_leg_kg=0.02..1.0,body.modal_mass_kg=0.003..0.2,body.natural_frequency_hz"
fit shear-weighted-wide t2nocyc.csv "surface.g0_npm=10..120,foot.rate_exponent,foot.beta_theta,foot.mode_mix=0..30,foot.m_leg_kg=0.02..1.0,body.modal_mass_kg=0.003..0.2,body.natural_frequency_hz"
fit jitter-body jit.csv "foot.m_leg_kg=0.02..1.0,body.modal_mass_kg=0.003..0.2,body.natural_frequency_hz,body.damping_ratio"

echo "== MST-Q on glass: the paper's optimum and the climbable set (1000, sampler seed 1) by foot spring" | tee "$out/mst-q.txt"
for k in 400 1000 1500; do
  echo "-- foot.k_foot_npm = $k" | tee -a "$out/mst-q.txt"
  $t2 --robot mst-q --surface glass foot.k_foot_npm=$k --set 1000 | tee -a "$out/mst-q.txt"
done
