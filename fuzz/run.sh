#!/usr/bin/env bash
# Runs every fuzz target (or the ones named) for a bounded time each, one job, one worker.
#
#   fuzz/run.sh                 # every target, 60 s each
#   SECONDS_PER_TARGET=300 fuzz/run.sh recording model
#
# Needs cargo-fuzz (`cargo install cargo-fuzz`) and libFuzzer, which needs a nightly compiler;
# on a stable toolchain RUSTC_BOOTSTRAP=1 unlocks the nightly flags (-Zsanitizer=...) it uses.
# Builds are release with debug assertions (overflow checks) and no sanitizer (the crates are
# safe Rust; -s address works too but is slower). The growing corpus is kept in fuzz/corpus/
# (git-ignored), seeded from fuzz/seeds/ and the repository's own example files; a crash is
# written to fuzz/artifacts/<target>/ and the script exits non-zero. A crashing input belongs
# in the owning crate's tests/fuzz-regressions/ folder, which runs as an ordinary test.
set -euo pipefail
cd "$(dirname "$0")"
SECS=${SECONDS_PER_TARGET:-60}
ALL=(profile_toml recording model urdf trajectory_file training_curves)
TARGETS=("$@")
[ ${#TARGETS[@]} -eq 0 ] && TARGETS=("${ALL[@]}")
export RUSTC_BOOTSTRAP=1

seed() { # seed TARGET FILE... : copy repository files into the target's corpus
  local t=$1; shift
  mkdir -p "corpus/$t"
  for f in "$@"; do [ -f "$f" ] && cp "$f" "corpus/$t/"; done
  return 0
}
seed profile_toml ../crates/ftfof-profile/profiles/*.toml ../crates/ftfof-kin/examples/*.toml
seed urdf ../crates/ftfof-kin/examples/*.urdf ../crates/ftfof-cli/tests/hostile/*.urdf
seed trajectory_file ../crates/ftfof-cli/tests/hostile/*.json
for t in "${ALL[@]}"; do
  seed "$t" seeds/"$t"/* ../crates/*/tests/fuzz-regressions/"$t"/*
done

status=0
for t in "${TARGETS[@]}"; do
  echo "== $t: ${SECS} s"
  mkdir -p "artifacts/$t"
  if ! cargo fuzz run -O -a -s none "$t" "corpus/$t" -- \
      -max_total_time="$SECS" -timeout=10 -rss_limit_mb=2048 -max_len=16384 \
      -print_final_stats=1 2> "artifacts/$t/log.txt"; then
    status=1
    echo "   CRASH: see fuzz/artifacts/$t/ (log.txt and crash-*)"
  fi
  grep -E "^Done|stat::number_of_executed_units|stat::peak_rss_mb|SUMMARY|panicked" \
    "artifacts/$t/log.txt" | sed 's/^/   /' || true
done
exit $status
