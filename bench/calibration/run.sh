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

echo "== the paper's Table 2 trajectories on physics-model.md's presets (T = 1 s, lift 64 mm)" | tee "$out/table2.txt"
$t2 --foot mst-m3f-v0 | tee -a "$out/table2.txt"
echo "== sensitivity to the assumed lift and duration (mst-m3f-v0)" | tee -a "$out/table2.txt"
for h in 0.03 0.04 0.05 0.064 0.08; do
  for T in 0.6 1.0 1.5; do
    $t2 --foot mst-m3f-v0 --lift $h --duration $T | awk -v h=$h -v T=$T 'NR>=3 && NR<=5 {printf "%s Fd %.2f jit %.0f snap %.2f | ", $1,$2,$4,$7} END{print "H",h,"T",T}'
  done
done | tee -a "$out/table2.txt"

# The fits of the first attempt (physics-model.md's foot, snap release: mst-m3f-v0), kept for the
# record: none reaches Table 2 (RESULTS.md, "First attempt").
v0="$out/mst-m3f-v0.toml"
$ftfof profile show mst-m3f > "$v0"
printf '\n[platform]\nfoot_preset = "mst-m3f-v0"\n' >> "$v0"
fit() { # name targets free
  $ftfof calibrate --profile "$v0" --targets "$here/$2" --surface painted --free "$3" \
    --starts 6 --max-evals 400 --seed 1 --out "$out/$1" --quiet --force | tee "$out/$1.log"
}
fit all-8 table2.csv "surface.g0_npm=15..120,foot.rate_exponent,foot.beta_theta,foot.mode_mix=0..10,foot.m_leg_kg=0.02..1.0,body.modal_mass_kg=0.003..0.2,body.natural_frequency_hz,body.damping_ratio"
fit no-cycloid t2nocyc.csv "surface.g0_npm=15..120,foot.rate_exponent,foot.beta_theta,foot.mode_mix=0..10,foot.a0_m,foot.m_leg_kg=0.02..1.0,body.modal_mass_kg=0.003..0.2,body.natural_frequency_hz"
fit shear-weighted-wide t2nocyc.csv "surface.g0_npm=10..120,foot.rate_exponent,foot.beta_theta,foot.mode_mix=0..30,foot.m_leg_kg=0.02..1.0,body.modal_mass_kg=0.003..0.2,body.natural_frequency_hz"
fit jitter-body jit.csv "foot.m_leg_kg=0.02..1.0,body.modal_mass_kg=0.003..0.2,body.natural_frequency_hz,body.damping_ratio"

# The ligament release (issue 16): the exploratory fit from physics-model.md's values with the
# ligament release switched on (the contact stiffness stood for the pad compliance there), then
# the fit of today's default preset (it starts from the preset and must stay where it is: the
# preset's values are this fit's, rounded to four digits).
lig="$out/mst-m3f-v0-ligament.toml"
cp "$v0" "$lig"
printf '\n[platform.body]\ndamping_ratio = 0.05\n\n[platform.foot]\nrelease = "ligament"\n' >> "$lig"
$ftfof calibrate --profile "$lig" --targets "$here/table2.csv" --surface painted \
  --free "surface.g0_npm=27.5..82.5,foot.k_leg_npm=500..5000,foot.process_zone_m=0.0005..0.006,foot.rate_exponent=0.1..0.8,foot.a0_m=0.0005..0.006,foot.m_leg_kg=0.05..0.5,body.modal_mass_kg=0.003..0.1,body.natural_frequency_hz=30..300,body.damping_ratio=0.02..0.3,foot.servo_damping_ratio=0.1..1.0,surface.contact_stiffness_npm=4000..15000" \
  --starts 10 --max-evals 500 --seed 1 --out "$out/ligament-from-v0" --quiet --force | tee "$out/ligament-from-v0.log"
$ftfof calibrate --profile mst-m3f --targets "$here/table2.csv" --surface painted \
  --free "surface.g0_npm=55..82.5,foot.k_leg_npm=500..5000,foot.process_zone_m=0.0005..0.006,foot.rate_exponent=0.2..0.8,foot.a0_m=0.0005..0.006,foot.m_leg_kg=0.05..0.5,body.modal_mass_kg=0.003..0.1,body.natural_frequency_hz=30..300,body.damping_ratio=0.05..0.3,foot.servo_damping_ratio=0.1..0.7,foot.k_foot_npm=5000..50000" \
  --starts 12 --max-evals 500 --seed 2 --out "$out/table2-default" --quiet --force | tee "$out/table2-default.log"
echo "== the default platform's Table 2 figures (noise-free) and the held-out random Bezier" | tee "$out/default.txt"
$t2 --noise-free | tee -a "$out/default.txt"
$t2 --set 1000 --place 6.11,141.30 | tee -a "$out/default.txt"
for h in 0.05 0.064 0.08; do
  for T in 0.8 1.0 1.2; do
    $t2 --noise-free --lift $h --duration $T | awk -v h=$h -v T=$T 'NR>=3 && NR<=5 {printf "%s Fd %.2f jit %.0f | ", $1,$2,$4} END{print "H",h,"T",T}'
  done
done | tee -a "$out/default.txt"

echo "== MST-Q on glass: the paper's optimum and the climbable set (1000, sampler seed 1) by foot spring" | tee "$out/mst-q.txt"
for k in 400 1000 1500; do
  echo "-- foot.k_foot_npm = $k" | tee -a "$out/mst-q.txt"
  $t2 --robot mst-q --surface glass foot.k_foot_npm=$k --set 1000 | tee -a "$out/mst-q.txt"
done
