"""Summary of one bench/compare/run.sh result folder: ratios (median and spread over rounds),
absolute times, hypervolumes and validation metrics, as Markdown.

usage: summarise.py RESULTS_DIR
"""

import csv
import glob
import json
import os
import re
import statistics as stats
import sys

res = sys.argv[1]


def jsonl(name):
    path = os.path.join(res, name)
    return [json.loads(l) for l in open(path) if l.strip()] if os.path.exists(path) else []


def spread(v):
    return f"{stats.median(v):.2f} (min {min(v):.2f}, max {max(v):.2f}, n = {len(v)})"


print("## Thread settings\n")
print("```\n" + open(os.path.join(res, "threads.txt")).read().strip() + "\n```\n")

# --- NSGA-II -----------------------------------------------------------------------------------
opt = jsonl("optimize_times.jsonl")
rounds = sorted({o["round"] for o in opt})
by = {(o["impl"], o["round"]): o for o in opt}
print("## NSGA-II, the FTFOF problem over two GRU surrogates\n")
print("| round | ours wall s | pymoo wall s | ratio | ours overhead ms/gen | pymoo overhead ms/gen | ratio | ours eval s | pymoo eval s | ratio |")
print("|---|---|---|---|---|---|---|---|---|---|")
rw, ro, re_ = [], [], []
for r in rounds:
    a, b = by.get(("ours", r)), by.get(("pymoo", r))
    if not (a and b):
        continue
    g = a["generations"] - 1
    oa, ob = a["optimizer_s"] / g * 1e3, b["optimizer_s"] / g * 1e3
    rw.append(b["process_wall_s"] / a["process_wall_s"])
    ro.append(ob / oa)
    re_.append(b["eval_s"] / a["eval_s"])
    print(f"| {r} | {a['process_wall_s']:.1f} | {b['process_wall_s']:.1f} | {rw[-1]:.2f} | {oa:.3f} | {ob:.3f} | {ro[-1]:.1f} | {a['eval_s']:.1f} | {b['eval_s']:.1f} | {re_[-1]:.2f} |")
if rw:
    print(f"\npymoo / ours, whole run (process wall): {spread(rw)}")
    print(f"pymoo / ours, optimizer overhead per generation: {spread(ro)}")
    print(f"pymoo / ours, evaluation (decode, sample, 2 GRU forwards, objectives): {spread(re_)}\n")

hv = jsonl("hypervolume.jsonl")
if hv:
    print("### Hypervolume of the final fronts (same evaluator, union normalisation, ref 1.1)\n")
    print("| round | front | points | feasible | hypervolume |")
    print("|---|---|---|---|---|")
    for h in hv:
        print(f"| {h['round']} | {h['front']} | {h['points']} | {h['feasible']} | {h['hypervolume']:.4f} |")
    print()

# --- training epochs ---------------------------------------------------------------------------
def epoch_times(pattern):
    out = []
    for path in sorted(glob.glob(os.path.join(res, pattern))):
        rows = list(csv.DictReader(open(path)))
        out.append([float(r["wall_time_s"]) for r in rows])
    return out


print("## Training epochs (F_d, H = 64, batch 32, same arrays and split)\n")
print("ours: (wall of EPOCHS + 1 epochs - wall of 1 epoch) / EPOCHS, from outside the process;")
print("torch: median of the per-epoch wall times after the first epoch (numba compilation).\n")
print("| loss | round | ours epoch s | torch median epoch s | ratio |")
print("|---|---|---|---|---|")
ours_ep = {(o["loss"], o["round"]): o["epoch_s"] for o in jsonl("ours_epoch_times.jsonl")}
for loss in ["dilate", "mse"]:
    ratios = []
    for r in rounds:
        a = ours_ep.get((loss, r))
        b = epoch_times(f"torch_train_{loss}_{r}/fd.loss.csv")
        if a is None or not b:
            continue
        mb = stats.median(b[0][1:] or b[0])
        ratios.append(mb / a)
        print(f"| {loss} | {r} | {a:.3f} | {mb:.3f} | {ratios[-1]:.1f} |")
    if ratios:
        print(f"| {loss} | all | | | **{spread(ratios)}** |")
print()

vm = jsonl("val_metrics.jsonl")
if vm:
    print("### Validation metrics after the same number of epochs (N, physical units)\n")
    print("| model | target | MSE | DTW | peak error |")
    print("|---|---|---|---|---|")
    for m in vm:
        print(f"| {m['model']} | {m['target']} | {m['mse']:.4f} | {m['dtw']:.3f} | {m['peak_error']:.4f} |")
    print()

# --- inference -------------------------------------------------------------------------------
print("## Batched GRU inference (T = 100 unless stated)\n")
ours = {}
path = os.path.join(res, "gemm_roofline.md")
if os.path.exists(path):
    for line in open(path):
        m = re.match(r"\| (\d+) \| (\d+) \| (\d+) \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \| (\d+) % \|", line)
        if m:
            b, h, t = (int(v) for v in m.groups()[:3])
            ours[(b, h, t)] = (float(m.group(5)), float(m.group(4)), float(m.group(6)))
print("| batch | H | n | threads | ours ms | torch ms (min) | torch / ours | ours GEMM GFLOP/s | plain sgemm GFLOP/s | share |")
print("|---|---|---|---|---|---|---|---|---|---|")
for t in jsonl("torch_forward.jsonl"):
    o = ours.get((t["batch"], t["H"], t["threads"])) if t["n"] == 100 else None
    if o:
        print(f"| {t['batch']} | {t['H']} | {t['n']} | {t['threads']} | {o[0]:.2f} | {t['forward_min_ms']:.2f} | {t['forward_min_ms'] / o[0]:.2f} | {o[2]:.1f} | {o[1]:.1f} | {100 * o[2] / o[1]:.0f} % |")
    else:
        print(f"| {t['batch']} | {t['H']} | {t['n']} | {t['threads']} | (criterion) | {t['forward_min_ms']:.2f} | | | | |")
print("\ntorch achieved GEMM GFLOP/s and torch.mm on the recurrent shape:")
for t in jsonl("torch_forward.jsonl"):
    print(f"- b{t['batch']} H{t['H']} n{t['n']} {t['threads']} thread(s): forward {t['gemm_gflops_achieved']:.1f} GFLOP/s, torch.mm {t['torch_mm_recurrent_gflops']:.1f} GFLOP/s")
