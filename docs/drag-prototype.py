#!/usr/bin/env python3
"""Prototypes of other drag-ratio estimators on real flights (numpy only),
to measure how much of the information the pipeline's IV (ivb) leaves:

    cargo build --release --example flight_samples
    python3 docs/drag-prototype.py [LOG...]

The samples are the gated flight samples the estimators get
(`examples/flight_samples.rs`, short holes filled), one run per reference
family joined on log time. The model (src/model.rs) in continuous time:

    y' = a (g phi - y),   phi' = p,   so   y'' = a (g p - y') + c

with `y` the lateral specific force, `p` the body rate, `a = lambda / m`
and `c` a constant (a gyro bias `b` gives `c = a g b`).

1. **State-variable-filter IV** (`svf_iv`): every signal through
   `F(s) = w^2 / (s + w)^2` (so `F s x` and `F s^2 x` are exact filtered
   derivatives), reset at each gap, the first `drop_s` after a reset
   dropped; the regression `F s^2 y = a (g F p - F s y) + c` by two-stage
   least squares with instruments `1, F r, F s r, F s^2 r` of each chosen
   reference family `r` (sticks `rcin`, attitude set point `att`,
   navigation targets `ntun`: one, or several at once):

       theta = (X'Z W Z'X)^-1 X'Z W Z'Y,   W = (Z'Z)^-1.

2. **Output error** (`output_error`): per block of `block_s` seconds, the
   model simulated from the measured gyro, `v' = g (phi0 + b t + Phi p) -
   a v`, `y = a v` with `Phi p` the integrated rate and free `v0, phi0, b`
   per block (the attitude's drift); `a` minimises the summed squared
   output error over a grid (parabolic refinement). The gyro's noise is
   small, so the accelerometer's noise does not bias it; the feedback of a
   disturbance through the controller can.

The sd of both is the block jackknife: with `K` leave-one-block-out
estimates `a_k`, `var = (K - 1) / K sum_k (a_k - mean)^2`. The halves are
the samples before and after the midpoint of the log's flight samples,
each estimated alone; `z = (a1 - a2) / sqrt(sd1^2 + sd2^2)`.
"""

import argparse
import os
import subprocess
import tempfile

import numpy as np

G = 9.81
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
LOGS = os.path.join(ROOT, "..", "shared", "data", "real-flight-logs")
DEFAULT = ["peterbarker_1.BIN", "erle-pxf_2014-11-10_103.BIN", "quiver-pt1_f006_00000130.BIN"]
FAMILIES = ("rcin", "att", "ntun")
GRID = np.linspace(0.02, 1.5, 149)


def samples(example, log, source, tmp):
    """The gated flight samples of `log` with the reference of `source`."""
    out = os.path.join(tmp, f"{os.path.basename(log)}.{source}.csv")
    with open(out, "w") as f:
        subprocess.run([example, log, source], stdout=f, check=True)
    return np.genfromtxt(out, delimiter=",", names=True)


def resets(d):
    """A new segment (a gap, a new rate) or a jump of the clock."""
    dt = np.diff(d["t_s"], prepend=d["t_s"][0] - d["period_s"][0])
    return (d["new_segment"] > 0) | (dt > 3 * d["period_s"])


def svf(x, dt, reset, w):
    """`F x, F s x, F s^2 x` with `F = w^2 / (s + w)^2`, restarted at each
    reset from `F x = x`, two semi-implicit Euler steps a sample."""
    n = len(x)
    out = np.zeros((3, n))
    x1 = x2 = 0.0
    for i in range(n):
        if reset[i]:
            x1, x2 = x[i], 0.0
        h = dt[i] / 2
        for _ in range(2):
            x2 += h * (w * w * (x[i] - x1) - 2 * w * x2)
            x1 += h * x2
        out[:, i] = x1, x2, w * w * (x[i] - x1) - 2 * w * x2
    return out


def since_reset(t, reset):
    out = np.zeros(len(t))
    last = t[0]
    for i in range(len(t)):
        if reset[i]:
            last = t[i]
        out[i] = t[i] - last
    return out


def jackknife(solve, k):
    """The estimate on all `k` blocks and its block-jackknife sd."""
    a = solve(None)
    loo = np.array([solve(j) for j in range(k)])
    return a, np.sqrt((k - 1) / k * np.sum((loo - loo.mean()) ** 2))


class SvfIv:
    """The filtered columns of one axis and every family's instruments."""

    def __init__(self, runs, axis, w, drop_s):
        base = runs["rcin"]
        self.t = base["t_s"]
        dt, reset = base["period_s"], resets(base)
        fy = svf(base["accel_" + axis], dt, reset, w)
        fp = svf(base["gyro_" + axis], dt, reset, w)
        self.y = fy[2]
        self.x = np.c_[G * fp[0] - fy[1], np.ones(len(self.t))]
        self.keep = since_reset(self.t, reset) > drop_s
        self.z = {}
        for fam, d in runs.items():
            i = np.clip(np.searchsorted(d["t_s"], self.t), 0, len(d) - 1)
            ok = np.abs(d["t_s"][i] - self.t) < 1e-4
            r = np.where(ok, d["ref_" + axis][i], 0.0)
            self.z[fam] = svf(r, dt, reset, w).T * ok[:, None]

    def estimate(self, fams, block_s=5.0, mask=None):
        z = np.c_[np.ones(len(self.t)), *[self.z[f] for f in fams]]
        m = self.keep if mask is None else self.keep & mask
        t = self.t[m]
        _, block = np.unique(((t - t[0]) // block_s).astype(int), return_inverse=True)
        k = block.max() + 1
        zm, xm, ym = z[m], self.x[m], self.y[m]
        sums = [(zm[b].T @ zm[b], zm[b].T @ xm[b], zm[b].T @ ym[b]) for b in (block == j for j in range(k))]

        def solve(leave):
            zz, zx, zy = (sum(s[i] for j, s in enumerate(sums) if j != leave) for i in range(3))
            wz = np.linalg.pinv(zz)
            return np.linalg.solve(zx.T @ wz @ zx, zx.T @ wz @ zy)[0]

        return jackknife(solve, k)


def output_error(d, axis, block_s, lo=-np.inf, hi=np.inf):
    """Output-error LS of `a` over blocks of `block_s` (module docs)."""
    m = (d["t_s"] >= lo) & (d["t_s"] < hi)
    t, dt = d["t_s"][m], d["period_s"][m]
    reset = resets(d)[m]
    reset[0] = True
    p, y = d["gyro_" + axis][m], d["accel_" + axis][m]
    block = np.zeros(len(t), int)
    start = t[0]
    for i in range(1, len(t)):
        if reset[i] or t[i] - start >= block_s:
            start = t[i]
            block[i] = block[i - 1] + 1
        else:
            block[i] = block[i - 1]
    decay = np.exp(-GRID[None, :] * dt[:, None])
    gain = (1 - decay) / GRID[None, :]
    # responses y = a v to the integrated rate, v0, phi0 and the drift b t
    resp = np.zeros((4, len(t), len(GRID)))
    v = np.zeros((4, len(GRID)))
    phi = s = 0.0
    for i in range(len(t)):
        if i == 0 or block[i] != block[i - 1]:
            v[:] = 0.0
            v[1] = 1.0
            phi = s = 0.0
        else:
            v = decay[i] * v + gain[i] * G * np.array([[phi], [0.0], [1.0], [s]])
            phi += p[i] * dt[i]
            s += dt[i]
        resp[:, i] = GRID * v
    sse = []
    for b in range(block.max() + 1):
        sel = block == b
        if sel.sum() < 20:
            continue
        row = np.zeros(len(GRID))
        for j in range(len(GRID)):
            a = resp[1:, sel, j].T
            r = y[sel] - resp[0, sel, j]
            th, *_ = np.linalg.lstsq(a, r, rcond=None)
            e = r - a @ th
            row[j] = e @ e
        sse.append(row)
    sse = np.array(sse)

    def solve(leave):
        tot = sse.sum(0) - (sse[leave] if leave is not None else 0)
        j = int(np.argmin(tot))
        if 0 < j < len(GRID) - 1:
            y0, y1, y2 = tot[j - 1 : j + 2]
            den = y0 - 2 * y1 + y2
            if den > 0:
                return GRID[j] + 0.5 * (GRID[1] - GRID[0]) * (y0 - y2) / den
        return GRID[j]

    return jackknife(solve, len(sse))


def line(what, a, sd, h1, h2):
    z = (h1[0] - h2[0]) / np.hypot(h1[1], h2[1])
    return (
        f"| {what} | {a:.3f} +- {sd:.3f} | {100 * sd / abs(a):.0f} % "
        f"| {h1[0]:.3f} +- {h1[1]:.3f} | {h2[0]:.3f} +- {h2[1]:.3f} | {z:+.2f} |"
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("logs", nargs="*", default=DEFAULT)
    ap.add_argument("--example", default=os.path.join(ROOT, "target", "release", "examples", "flight_samples"))
    ap.add_argument("--w", type=float, default=2.0, help="SVF bandwidth, rad/s")
    ap.add_argument("--drop-s", type=float, default=2.0, help="s dropped after a reset")
    ap.add_argument("--oe-block-s", type=float, default=8.0)
    ap.add_argument("--jk-block-s", type=float, default=5.0, help="jackknife block of the SVF IV, s")
    a = ap.parse_args()
    print("| log, axis, method (instruments) | a +- sd (1/s) | rel. sd | first half | second half | halves differ by |")
    print("| --- | --- | --- | --- | --- | --- |")
    with tempfile.TemporaryDirectory() as tmp:
        for log in a.logs:
            path = log if os.path.exists(log) else os.path.join(LOGS, log)
            runs = {f: samples(a.example, path, f, tmp) for f in FAMILIES}
            name = os.path.basename(path)
            t = runs["rcin"]["t_s"]
            mid = 0.5 * (t[0] + t[-1])
            for axis, axis_name in (("r", "roll"), ("p", "pitch")):
                model = SvfIv(runs, axis, a.w, a.drop_s)
                for fams in (("rcin",), ("att",), ("ntun",), ("rcin", "ntun"), FAMILIES):
                    est = model.estimate(fams, a.jk_block_s)
                    h1 = model.estimate(fams, a.jk_block_s, mask=model.t < mid)
                    h2 = model.estimate(fams, a.jk_block_s, mask=model.t >= mid)
                    print(line(f"`{name}` {axis_name}, SVF IV ({' + '.join(fams)})", *est, h1, h2))
                d = runs["rcin"]
                est = output_error(d, axis, a.oe_block_s)
                h1 = output_error(d, axis, a.oe_block_s, hi=mid)
                h2 = output_error(d, axis, a.oe_block_s, lo=mid)
                print(line(f"`{name}` {axis_name}, output error ({a.oe_block_s:g} s blocks)", *est, h1, h2))


if __name__ == "__main__":
    main()
