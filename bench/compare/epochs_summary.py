"""Medians, spreads and ratios of the epoch times written by epochs.sh (one JSON object a line)."""
import json
import statistics
import sys

rows = [json.loads(line) for line in open(sys.argv[1]) if line.strip()]
print("| loss | rounds | ours epoch s, median (min–max) | torch epoch s, median (min–max) | torch / ours per round | median ratio |")
print("|---|---|---|---|---|---|")
for loss in ("dilate", "mse"):
    sel = [r for r in rows if r["loss"] == loss]
    if not sel:
        continue
    ours = [r["ours_epoch_s"] for r in sel]
    torch = [r["torch_epoch_s"] for r in sel]
    ratios = [t / o for o, t in zip(ours, torch)]
    print(
        f"| {loss} | {len(sel)} | {statistics.median(ours):.3f} ({min(ours):.3f}–{max(ours):.3f}) "
        f"| {statistics.median(torch):.3f} ({min(torch):.3f}–{max(torch):.3f}) "
        f"| {', '.join(f'{x:.1f}' for x in ratios)} | **{statistics.median(ratios):.1f}** |"
    )
