"""The thrust channel's residual against the measured climb rate on the real flights.

    cargo run --release --example thrust_inflow > blocks.csv
    python3 docs/thrust_inflow_fit.py blocks.csv

Per flight, y0 = beta ln cbar + p ln(V/V_ref) - ln f_z (the flight's last learned beta and p,
no inflow term), less its running median over 60 blocks (30 s): what is left of y on the time
scale of a climb. Printed: its mean in bins of the measured climb rate w (|a_h| < any), in bins of
the lateral specific force |a_h| at |w| < 0.3, and least-squares fits of it on w, w+ = max(w, 0),
w- = min(w, 0) and the lateral force about its own running median (blocks with w > -2 m/s).
"""
import collections
import csv
import sys

import numpy as np

rows = list(csv.DictReader(open(sys.argv[1])))
by = collections.defaultdict(list)
for x in rows:
    by[x["file"]].append(x)
W, AH, Y, AHD = [], [], [], []


def detrend(v):
    return np.array([v[i] - np.median(v[max(0, i - 30) : i + 30]) for i in range(len(v))])


for f, r in by.items():
    g = lambda k: np.array([float(x[k]) if x[k] else np.nan for x in r])
    x1, z, x2, w = g("x1"), g("z"), np.nan_to_num(g("x2")), g("climb")
    ah = np.hypot(g("ax"), g("ay"))
    y0 = float(r[-1]["beta"]) * x1 + float(r[-1]["p"]) * x2 - z
    W += list(w)
    AH += list(ah)
    Y += list(detrend(y0))
    AHD += list(detrend(ah))
W, AH, Y, AHD = map(np.array, (W, AH, Y, AHD))
ok = ~np.isnan(W)
print("w bin (m/s): blocks, mean residual, sd")
for lo, hi in [(-9, -2), (-2, -1), (-1, -0.5), (-0.5, -0.2), (-0.2, 0.2), (0.2, 0.5), (0.5, 1), (1, 2), (2, 9)]:
    m = ok & (W >= lo) & (W < hi)
    if m.sum():
        print(f"  [{lo:4.1f},{hi:4.1f}): {m.sum():5d} {Y[m].mean():+.4f} {Y[m].std():.4f}")
print("|a_h| bin (m/s^2) at |w| < 0.3: blocks, mean residual, sd")
for lo, hi in [(0, 0.3), (0.3, 0.6), (0.6, 1), (1, 1.5), (1.5, 2), (2, 3), (3, 9)]:
    m = ok & (AH >= lo) & (AH < hi) & (np.abs(W) < 0.3)
    if m.sum():
        print(f"  [{lo:.1f},{hi:.1f}): {m.sum():5d} {Y[m].mean():+.4f} {Y[m].std():.4f}")
sel = ok & (W > -2)
wp, wm = np.maximum(W, 0), np.minimum(W, 0)
for names, cols in [([], []), (["w"], [W]), (["w+"], [wp]), (["w+", "w-"], [wp, wm]), (["w+", "w-", "a_h"], [wp, wm, AHD])]:
    X = np.column_stack([c[sel] for c in cols] + [np.ones(sel.sum())])
    b = np.linalg.lstsq(X, Y[sel], rcond=None)[0]
    e = Y[sel] - X @ b
    print("  fit", " ".join(f"{n} {v:+.4f}" for n, v in zip(names, b)), f"residual rms {e.std():.4f}")
