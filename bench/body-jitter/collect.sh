#!/usr/bin/env bash
# Copies the small files summarise.py reads (compare/table.json, the manifest's stage times, models/*.train.json,
# times.txt, study.toml) from an evidence output folder into DEST, so RESULTS.md can be
# regenerated from the repository: bench/body-jitter/collect.sh OUT DEST
set -euo pipefail
src="$1"; dest="$2"
mkdir -p "$dest"
cp "$src/study.toml" "$dest/" 2>/dev/null || true
cp "$src/times.txt" "$dest/" 2>/dev/null || true
for d in "$src"/mst-*-s*-fb "$src"/mst-*-s*-paper; do
  [ -d "$d" ] || continue
  n=$(basename "$d")
  [ -f "$d/compare/table.json" ] || continue
  mkdir -p "$dest/$n/compare" "$dest/$n/models"
  cp "$d/compare/table.json" "$dest/$n/compare/"
  # The stage wall times only (the manifest's file hashes are large).
  if [ -f "$d/manifest.json" ]; then python3 -c "import json,sys;m=json.load(open(sys.argv[1]));json.dump({'stages':[{'name':s['name'],'status':s['status'],'wall_time_s':s.get('wall_time_s')} for s in m['stages']]},open(sys.argv[2],'w'),indent=1)" "$d/manifest.json" "$dest/$n/stages.json"; fi
  for t in "$d"/models/*.train.json; do if [ -f "$t" ]; then cp "$t" "$dest/$n/models/"; fi; done
done
