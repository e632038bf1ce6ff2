#!/usr/bin/env python3
"""Table of bench/refine/best.sh: the one-shot pick against the best measured trajectory.

Usage: python3 bench/refine/summarise_best.py OUT_DIR
"""
import json
import sys
from pathlib import Path


def fmt(v, digits):
    return "—" if v is None else f"{v:.{digits}f}"


def main(out: Path) -> None:
    print("| robot | seed | trajectory | from | detached | max F_d (N) | max jitter, whole trial (m/s²) | detachment jitter (m/s²) | measured trajectories |")
    print("|---|---|---|---|---|---|---|---|---|")
    for robot in ["mst-m3f", "mst-q"]:
        for seed in [1, 2, 3]:
            path = out / f"{robot}-s{seed}" / "refine" / "refine.json"
            if not path.exists():
                print(f"| {robot} | {seed} | (no refine.json) | | | | | | |")
                continue
            r = json.loads(path.read_text())
            rounds = r["rounds"]
            n = sum(len(x.get("archived", [])) for x in rounds)
            pick = rounds[0]["pick"]
            print(f"| {robot} | {seed} | one-shot pick | round 0 | {pick['detached']} | "
                  f"{fmt(pick['max_detachment_force_n'], 3)} | {fmt(pick['max_body_jitter_mps2'], 1)} | "
                  f"{fmt(pick['max_detachment_jitter_mps2'], 1)} | |")
            last = rounds[-1]["pick"]
            print(f"| {robot} | {seed} | last round's pick | round {rounds[-1]['round']} | {last['detached']} | "
                  f"{fmt(last['max_detachment_force_n'], 3)} | {fmt(last['max_body_jitter_mps2'], 1)} | "
                  f"{fmt(last['max_detachment_jitter_mps2'], 1)} | |")
            b = r.get("best")
            if b is None:
                print(f"| {robot} | {seed} | best measured | none detached | | | | | {n} |")
                continue
            m = b["measured"]
            print(f"| {robot} | {seed} | best measured ({b['id']}) | {b['source']} of round {b['round']} | "
                  f"{m['detached']} | {fmt(m['max_detachment_force_n'], 3)} | {fmt(m['max_body_jitter_mps2'], 1)} | "
                  f"{fmt(m['max_detachment_jitter_mps2'], 1)} | {n} |")


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).parent / "results-best"))
