"""Batched inference of torch.nn.GRU + Linear (the surrogate's shape) on CPU, timed the way
dilate.md section 2 did: inference mode, minimum and median over repetitions after warm-ups.
Also times torch.mm (MKL sgemm) on the GRU's recurrent GEMM shape, for the GEMM roofline.

usage: gru_forward.py [--threads 2] [--reps 30] [--cases 200x64x100,...]   (batch x H x n)
Prints one JSON line per case.
"""

import argparse
import json
import time

import torch


def best_and_median(f, reps, warm=3):
    for _ in range(warm):
        f()
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    ts.sort()
    return ts[0], ts[len(ts) // 2]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--reps", type=int, default=30)
    ap.add_argument("--cases", default="200x64x100")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(1)
    for case in a.cases.split(","):
        b, h, n = (int(v) for v in case.split("x"))
        gru = torch.nn.GRU(5, h, batch_first=True).eval()
        head = torch.nn.Linear(h, 1).eval()
        x = torch.randn(b, n, 5)
        with torch.inference_mode():
            fwd = lambda: head(gru(x)[0])  # noqa: E731
            tmin, tmed = best_and_median(fwd, a.reps)
            hs, w = torch.randn(b, h), torch.randn(3 * h, h)
            mm = lambda: [torch.mm(hs, w.t()) for _ in range(n)]  # noqa: E731
            mmin, _ = best_and_median(mm, a.reps)
        flops = 2.0 * n * (b * h * 3 * h + b * 5 * 3 * h)
        print(json.dumps({
            "impl": "torch", "threads": torch.get_num_threads(), "batch": b, "H": h, "n": n,
            "forward_min_ms": tmin * 1e3, "forward_median_ms": tmed * 1e3,
            "gemm_gflops_achieved": flops / tmin / 1e9,
            "torch_mm_recurrent_gflops": 2.0 * n * b * h * 3 * h / mmin / 1e9,
        }))


if __name__ == "__main__":
    main()
