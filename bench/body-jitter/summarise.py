#!/usr/bin/env python3
"""Issue-17 evidence table from the folders evidence.sh writes.

Per robot and seed: the RHS pick of (a) the paper's objective set and (b) the paper's set plus
f_b1 (max predicted body acceleration) right after f_s1, measured on the virtual platform by
`ftfof compare` (compare/table.json): max F_d, whole-trial body jitter, detachment-window
jitter, landing-window jitter, max F_p, and the polynomial baseline of the same comparison.

The decision rule of the issue: (b) must beat the polynomial in whole-trial body jitter in every
seed, and cost no more than 10 % of the F_d reduction: (b)'s reduction of max F_d against the
polynomial must be at least 90 % of (a)'s, in every seed.

Usage: python3 bench/body-jitter/summarise.py OUT_DIR... > bench/body-jitter/RESULTS.md
"""
import json
import os
import re
import sys


def load(path):
    try:
        with open(path) as f:
            t = json.load(f)
    except (OSError, ValueError):
        return None
    rows = {r["trajectory"]: r for r in t["rows"]}
    return rows


def f(v, d=2):
    return "–" if v is None else f"{v:.{d}f}"


def main():
    dirs = sys.argv[1:] or [os.path.join(os.path.dirname(__file__), "results")]
    print("# Issue 17: the body-jitter objective f_b1, evidence\n")
    print("Regenerate: `bench/body-jitter/evidence.sh OUT [STUDY]` for each study, then "
          "`python3 bench/body-jitter/summarise.py OUT... > bench/body-jitter/RESULTS.md`. "
          "(a) = the paper's objective set, (b) = the paper's set with f_b1 right after f_s1; "
          "both picks and the polynomial measured by `ftfof compare` on the virtual platform "
          "(the profiles' surfaces: painted for MST-M3F, glass for MST-Q; the run's seed; the "
          "baselines' lift height is each pick's apex, so the polynomial differs between (a) and (b)). "
          "Jitter = max |a_body| of the IMU (m/s²): whole trial, detachment window "
          "[0, t_switch + 50 ms], landing window (grid instants t ≥ T2). "
          "ΔF_d = change of max F_d against the polynomial (%). – = not measured (the pad did "
          "not detach, or the run is missing).\n")
    for out in dirs:
        study(out)


def study(out):
    first = ""
    try:
        first = open(os.path.join(out, "study.toml")).readline().lstrip("# ").strip()
    except OSError:
        pass
    print(f"## {os.path.basename(os.path.normpath(out))}: {first}\n")
    names = sorted(os.listdir(out))
    keys = sorted({m.group(1, 2) for n in names if (m := re.match(r"(mst-[a-z0-9]+)-s(\d+)-fb$", n))},
                  key=lambda k: (k[0], int(k[1])))
    times = {}
    tp = os.path.join(out, "times.txt")
    if os.path.exists(tp):
        for line in open(tp):
            parts = line.split()
            times[parts[0]] = dict(p.split("=") for p in parts[1:])
    print("| robot | seed | set | max F_d (N) | ΔF_d vs poly (%) | jitter whole (m/s²) | poly whole | "
          "jitter detachment | poly detachment | jitter landing | max F_p (N) | pick beats poly (whole)? |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    verdict = {}
    for robot, seed in keys:
        base = f"{robot}-s{seed}"
        res = {}
        for tag, folder in [("a", f"{base}-paper"), ("b", f"{base}-fb")]:
            res[tag] = load(os.path.join(out, folder, "compare", "table.json"))
        for tag in ["a", "b"]:
            rows = res[tag]
            if rows is None:
                print(f"| {robot} | {seed} | ({tag}) | missing | | | | | | | | |")
                continue
            o, p = rows.get("optimal"), rows.get("polynomial")
            dfd = o.get("fd_change_vs_polynomial_pct") if o else None
            beats = None
            if o and p and o.get("max_body_jitter_mps2") is not None and p.get("max_body_jitter_mps2") is not None:
                beats = o["max_body_jitter_mps2"] < p["max_body_jitter_mps2"]
            print(f"| {robot} | {seed} | ({tag}) | {f(o and o.get('max_detachment_force_n'))} | {f(dfd, 1)} | "
                  f"{f(o and o.get('max_body_jitter_mps2'), 1)} | {f(p and p.get('max_body_jitter_mps2'), 1)} | "
                  f"{f(o and o.get('max_detachment_jitter_mps2'), 1)} | {f(p and p.get('max_detachment_jitter_mps2'), 1)} | "
                  f"{f(o and o.get('max_landing_jitter_mps2'), 1)} | {f(o and o.get('max_prepressure_n'))} | "
                  f"{'–' if beats is None else ('yes' if beats else 'no')} |")
        a, b = res["a"], res["b"]
        ok_j = ok_fd = None
        if a and b and b.get("optimal") and b.get("polynomial"):
            ob, pb = b["optimal"], b["polynomial"]
            if ob.get("max_body_jitter_mps2") is not None and pb.get("max_body_jitter_mps2") is not None:
                ok_j = ob["max_body_jitter_mps2"] < pb["max_body_jitter_mps2"]
            da = a["optimal"].get("fd_change_vs_polynomial_pct") if a.get("optimal") else None
            db = ob.get("fd_change_vs_polynomial_pct")
            if da is not None and db is not None:
                # Reductions are negative changes; (b) may give up at most 10 % of (a)'s.
                ok_fd = (-db) >= 0.9 * (-da) if da < 0 else db <= da
        verdict[(robot, seed)] = (ok_j, ok_fd)
    print("\n### The decision rule per seed\n")
    print("| robot | seed | (b) beats the polynomial in whole-trial jitter | (b) keeps ≥ 90 % of (a)'s F_d reduction | fb run (s) | (a) optimize + compare (s) |")
    print("|---|---|---|---|---|---|")
    yn = lambda v: "–" if v is None else ("yes" if v else "no")
    for (robot, seed), (j, d) in verdict.items():
        t = times.get(f"{robot}-s{seed}", {})
        print(f"| {robot} | {seed} | {yn(j)} | {yn(d)} | {t.get('fb_run_s', '–')} | {t.get('paper_optimize_compare_s', '–')} |")
    all_ok = bool(verdict) and all(j and d for j, d in verdict.values())
    missing = [r for r in ("mst-m3f", "mst-q") if not any(k[0] == r for k in keys)]
    print(f"\nRule met in every seed measured in this study: **{'yes' if all_ok else 'no'}**"
          + (f" (not run: {', '.join(missing)})." if missing else "."))
    print("\n### Cost of the body model in the (b) runs\n")
    print("Stage wall times from each run's manifest.json (s); the fb share of training is its "
          "epochs over all epochs (the three models train on the same trials, one after the other, "
          "so an epoch costs the same). (a) = `ftfof optimize` + `ftfof compare` with the paper's set "
          "on the same models (times.txt).\n")
    print("| run | train (s) | epochs F_d / F_p / fb | fb share of training (s) | optimize with fb (s) | (a) optimize + compare (s) | whole (b) run (s) | (a)-equivalent run (s) | ratio |")
    print("|---|---|---|---|---|---|---|---|---|")
    for robot, seed in keys:
        d = os.path.join(out, f"{robot}-s{seed}-fb")
        try:
            mp = os.path.join(d, "manifest.json")
            m = json.load(open(mp if os.path.exists(mp) else os.path.join(d, "stages.json")))
            st = {s["name"]: s.get("wall_time_s") or 0.0 for s in m["stages"]}
            ep = [json.load(open(os.path.join(d, "models", f"{t}.train.json")))["epochs"] for t in ["fd", "fp", "fb"]]
        except (OSError, ValueError, KeyError):
            continue
        fb_s = st.get("train", 0.0) * ep[2] / sum(ep)
        whole = sum(st.values())
        a_opt = float(times.get(f"{robot}-s{seed}", {}).get("paper_optimize_compare_s", "nan"))
        a_run = whole - fb_s - st.get("optimize", 0.0) - st.get("compare", 0.0) + a_opt
        print(f"| {robot}-s{seed} | {st.get('train', 0):.0f} | {ep[0]} / {ep[1]} / {ep[2]} | {fb_s:.0f} | "
              f"{st.get('optimize', 0):.0f} | {a_opt:.0f} | {whole:.0f} | {a_run:.0f} | {whole / a_run:.2f} |")


if __name__ == "__main__":
    main()
