"""What the thrust track's stated sd must carry on the real flights (docs/thrust.md, "The track's
stated sd").

    cargo run --release --example thrust_inflow > blocks.csv
    python3 docs/thrust_track_sd.py blocks.csv

Per flight segment of at least 40 blocks, y = beta ln cbar + p ln(V/V_ref) + k w - ln f_z under the
segment's last learned beta, p and k (0 for a missing voltage or climb rate). Printed:

1. the semi-variogram sqrt(mean (y(t + L) - y(t))^2 / 2) at lags of 0.5 to 120 s: a level that
   keeps wandering past the AR(1)'s block or two;
2. a block's distance from the median of its 12 neighbours against the step of ln cbar from the
   block before, in bins, and the least-squares fit r^2 = a + (c Dx1)^2 (all flights pooled);
3. the residual rms of y less its mean, and with a trend in time, the load term Q = sum cbar^1.5 dt
   (the charge drawn) and the lateral specific force a_h fitted per flight.
"""
import collections
import csv
import math
import sys

import numpy as np


def num(x):
    try:
        return float(x)
    except ValueError:
        return float("nan")


def segments(path):
    by = collections.defaultdict(list)
    for r in csv.DictReader(open(path)):
        by[(r["file"], r["seg"])].append(r)
    for (name, seg), rs in by.items():
        if len(rs) < 40:
            continue
        last = rs[-1]
        beta, p, k = num(last["beta"]), num(last["p"]), num(last["k"])
        col = lambda c: np.array([num(r[c]) for r in rs])
        x2 = col("x2")
        has_v = not np.all(np.isnan(x2))
        x2, x3 = np.nan_to_num(x2), np.nan_to_num(col("climb"))
        x1, z, t = col("x1"), col("z"), col("end_s")
        y = beta * x1 + p * x2 + k * x3 - z
        a_h = np.hypot(col("ax"), col("ay"))
        yield name, seg, has_v, t, x1, y, a_h


def variogram(t, y, lag):
    j, d = 0, []
    for i in range(len(t)):
        while j < len(t) and t[j] - t[i] < lag - 1e-6:
            j += 1
        if j < len(t) and abs(t[j] - t[i] - lag) < 1e-6:
            d.append(y[j] - y[i])
    return math.sqrt(np.mean(np.square(d)) / 2) if len(d) > 5 else float("nan")


def main(path):
    segs = list(segments(path))
    lags = [0.5, 2, 8, 30, 60, 120]
    print("| flight | voltage | " + " | ".join(f"L = {l:g} s" for l in lags) + " |")
    for name, seg, has_v, t, x1, y, _ in segs:
        g = " | ".join(f"{variogram(t, y, l):.4f}" for l in lags)
        print(f"| {name} {seg} | {'yes' if has_v else 'no'} | {g} |")

    steps, dist = [], []
    for _, _, _, t, x1, y, _ in segs:
        for i in range(6, len(y) - 6):
            if abs(t[i] - t[i - 1] - 0.5) > 1e-6:
                continue
            near = np.r_[y[i - 6 : i], y[i + 1 : i + 7]]
            dist.append(y[i] - np.median(near))
            steps.append(abs(x1[i] - x1[i - 1]))
    steps, dist = np.array(steps), np.array(dist)
    print("\n| step of ln cbar | blocks | rms distance | 99th percentile |")
    edges = [0, 0.02, 0.04, 0.08, 0.12, 0.16, 0.2, 0.3]
    for lo, hi in zip(edges, edges[1:]):
        m = (steps >= lo) & (steps < hi)
        if m.any():
            rms = math.sqrt(np.mean(dist[m] ** 2))
            p99 = np.quantile(np.abs(dist[m]), 0.99)
            print(f"| {lo:.2f} to {hi:.2f} | {m.sum()} | {rms:.4f} | {p99:.3f} |")
    a = np.column_stack([np.ones_like(steps), steps**2])
    fit = np.linalg.lstsq(a, dist**2, rcond=None)[0]
    print(f"r^2 = {fit[0]:.2e} + ({math.sqrt(max(fit[1], 0)):.2f} Dx1)^2")

    print("\n| flight | blocks | voltage | no term | + a t | + b Q | + c a_h | + a t + c a_h |")
    for name, seg, has_v, t, x1, y, a_h in segs:
        dt = np.r_[0.5, np.minimum(np.diff(t), 5.0)]
        q = np.cumsum(np.exp(x1) ** 1.5 * dt)

        def rms(*cols):
            a = np.column_stack([np.ones(len(y))] + list(cols))
            s = np.linalg.lstsq(a, y, rcond=None)[0]
            return math.sqrt(np.mean((y - a @ s) ** 2))

        r = [rms(), rms(t), rms(q), rms(a_h), rms(t, a_h)]
        cells = " | ".join(f"{v:.4f}" for v in r)
        print(f"| {name} {seg} | {len(y)} | {'yes' if has_v else 'no'} | {cells} |")


if __name__ == "__main__":
    main(sys.argv[1])
