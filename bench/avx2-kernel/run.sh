#!/usr/bin/env bash
# Before/after of the AVX2 + FMA GRU kernel (issue 22): the whole default study (`ftfof run
# --quiet`, MST-M3F, seed 1, early stopping on), alternating two binaries; prints each stage's
# wall time from the manifest, the GEMM path it recorded, every model's validation metrics and
# the final front's hypervolume, and whether the outputs are byte-identical.
#
#   bench/avx2-kernel/run.sh BEFORE_BIN AFTER_BIN [ROUNDS] [OUT]
set -euo pipefail
before=$1 after=$2 rounds=${3:-1} out=${4:-/tmp/avx2-kernel}
rm -rf "$out" && mkdir -p "$out"
for r in $(seq 1 "$rounds"); do
  for which in after before; do
    bin=$before; [ "$which" = after ] && bin=$after
    dir="$out/$which-$r"
    echo "== round $r $which, load $(cut -d' ' -f1 /proc/loadavg)"
    /usr/bin/time -f "%e s wall, %U s user" "$bin" run --out "$dir" --quiet > "$dir.log" 2>&1 || true
    tail -1 "$dir.log"
    python3 - "$dir" <<'PY'
import json, sys, glob, os
d = sys.argv[1]
m = json.load(open(os.path.join(d, "manifest.json")))
print("  kernel", m["determinism"].get("gemm_kernel"),
      " stages", {s["name"]: round(s["wall_time_s"], 1) for s in m["stages"]})
for f in sorted(glob.glob(os.path.join(d, "models*", "*.train.json"))):
    j = json.load(open(f))
    keys = {k: v for k, v in j.items() if isinstance(v, (int, float))}
    print("  ", os.path.relpath(f, d), json.dumps(keys, sort_keys=True)[:400])
for f in ["optimize/optimize.json", "optimize.json"]:
    p = os.path.join(d, f)
    if os.path.exists(p):
        j = json.load(open(p))
        print("  ", f, {k: v for k, v in j.items() if "hv" in k.lower() or "hyper" in k.lower()})
PY
  done
  for f in $(cd "$out/before-$r" && find . -name '*.safetensors' -o -name pareto.csv -o -name selected.json | sort); do
    cmp -s "$out/before-$r/$f" "$out/after-$r/$f" || echo "round $r: $f differs"
  done
done
