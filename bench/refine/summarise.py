#!/usr/bin/env python3
"""Tables of the issue-10 evidence from the folders bench/refine/evidence.sh wrote.

Per run: the RHS pick of one-shot FTFOF (refine round 0) and of the last refinement round,
both measured on the virtual platform with refine's fixed measurement seed: max F_d, max body
jitter during detachment, the surrogates' F_d peak error at the pick, its RMS distance to the
nearest training trajectory, the front's platform hypervolume; then means over the seeds.
Usage: python3 summarise.py RESULTS_DIR > RESULTS_DIR/summary.md
"""
import json
import os
import statistics
import sys


def load(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def fmt(v, d=3):
    return "—" if v is None else f"{v:.{d}f}"


def main(root):
    variants = ["single", "ens", "guard", "fguard"]
    robots = ["mst-m3f", "mst-q"]
    print("| variant | robot | seed | pick | detached | max F_d (N) | detachment jitter (m/s²) "
          "| F_d peak error at pick (N) | distance to data (mm) | front HV (platform) | rounds |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    means = {}
    for v in variants:
        for r in robots:
            for seed in (1, 2, 3):
                d = os.path.join(root, f"{v}-{r}-s{seed}")
                ref = load(os.path.join(d, "refine", "refine.json"))
                if ref is None:
                    print(f"| {v} | {r} | {seed} | (no refinement: see {v}-{r}-s{seed}.*.log) "
                          "| | | | | | | |")
                    continue
                rounds = ref["rounds"]
                last = rounds[-1]
                done = len(rounds) - 1
                note = f"{done}" + (" (stopped)" if ref.get("stopped_early") else "")
                for label, rec, opt in (("one-shot", rounds[0], "optimize"),
                                        (f"refined (round {last['round']})", last,
                                         f"refine/round-{last['round']}/optimize" if done else "optimize")):
                    unc = load(os.path.join(d, opt, "selected.uncertainty.json")) or {}
                    dist = unc.get("data_distance_m")
                    p = rec["pick"]
                    print(f"| {v} | {r} | {seed} | {label} | {p['detached']} "
                          f"| {fmt(p['max_detachment_force_n'])} "
                          f"| {fmt(p['max_detachment_jitter_mps2'], 1)} "
                          f"| {fmt(p['fd_peak_error_n'])} "
                          f"| {fmt(dist * 1e3 if dist is not None else None, 2)} "
                          f"| {fmt(rec['hv_platform'], 4)} | {note} |")
                    key = (v, r, label.split(" ")[0])
                    m = means.setdefault(key, {"fd": [], "jit": [], "err": [], "nodetach": 0})
                    if p["detached"]:
                        m["fd"].append(p["max_detachment_force_n"])
                        if p["max_detachment_jitter_mps2"] is not None:
                            m["jit"].append(p["max_detachment_jitter_mps2"])
                        if p["fd_peak_error_n"] is not None:
                            m["err"].append(p["fd_peak_error_n"])
                    else:
                        m["nodetach"] += 1
    print()
    print("Means over the seeds whose pick detached (n = how many of 3):")
    print()
    print("| variant | robot | pick | n | max F_d (N) | detachment jitter (m/s²) "
          "| F_d peak error at pick (N) |")
    print("|---|---|---|---|---|---|---|")
    mean = lambda xs: statistics.mean(xs) if xs else None
    for (v, r, which), m in means.items():
        print(f"| {v} | {r} | {which} | {len(m['fd'])} | {fmt(mean(m['fd']))} "
              f"| {fmt(mean(m['jit']), 1)} | {fmt(mean(m['err']))} |")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "results"))
