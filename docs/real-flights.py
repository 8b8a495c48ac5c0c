#!/usr/bin/env python3
"""Regenerates the tables of docs/real-flights.md from the sixteen real
flights of ../shared/data/real-flight-logs, with the massest binary:

    cargo build --release && python3 docs/real-flights.py

Per log and axis: the modes (the data's README), the seconds used, the
reference, the summary's ratio (ivb, its segments since take-off pooled:
the summary's `pooled.flight`) +- sd, its relative sd, the two halves of
the airborne part (`replay --to` and `--from` its midpoint) and their
difference in combined sd, or why the log gives nothing; the rms of those
differences. Then, per vehicle that flew several flights, a calibration
on one of them at an assumed mass and what the others give with it; the
reference by flight mode on the DataFlash logs; the default reference
against `auto` on all sixteen. Everything between the markers
`<!-- generated -->` and `<!-- end generated -->` is replaced; the rest of
the file is left as written.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
AXES = ("roll", "pitch")
# the vehicles that flew several flights, and the mass each is assumed to
# have for the calibration (Quiver: its design mass; the others have none
# in their logs or sources)
GROUPS = [
    ("Quiver PT1 (ArduCopter 4.5, 25 Hz)", "quiver-pt1_", 18.0),
    ("Erle PXF (ArduCopter 3.3, 50 Hz)", "erle-pxf_", 1.2),
    ("FSYR coaxial octo (PX4 1.14, 200 Hz)", "fsyr-x8_", 2.0),
]


def run(cmd):
    return subprocess.run(cmd, capture_output=True, text=True)


def replay(massest, path, tmp, extra=(), calibration=None, env=None):
    out = os.path.join(tmp, "s.json")
    cmd = [massest, "replay", path, "--summary-json", out, *extra]
    if calibration:
        cmd += ["--calibration", calibration]
    r = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, **(env or {})})
    if not os.path.exists(out):
        sys.exit(f"{' '.join(cmd)}: {r.stderr}")
    with open(out) as f:
        s = json.load(f)
    os.remove(out)
    return s


def headline(s):
    return (s.get("estimates") or {}).get(s["method"], {})


def pooled_ratio(s, span="flight"):
    """The summary's pooled ratios per axis: [ratio, sd, segments, chi2, dof]."""
    p = (s.get("pooled") or {}).get(span, {})
    return {k: [v["ratio"], v["sd"], v["segments"], v["chi2"], v["dof"]] for k, v in p.items()}


def modes(data):
    """The modes column of the data's README, per file."""
    out = {}
    with open(os.path.join(data, "README.md")) as f:
        for line in f:
            cells = [c.strip() for c in line.split("|")]
            if len(cells) > 11 and cells[1].startswith("`"):
                out[cells[1].strip("`")] = cells[10]
    return out


def reference(s):
    fmt = s["format"]
    return {"dataflash": "sticks, RCIN", "ulog": "sticks, input_rc"}.get(fmt, "sticks, RC_CHANNELS")


def fmt_ratio(r):
    return f"{r[0]:.3f} +- {r[1]:.3f}" if r else "-"


def halves(massest, path, s, tmp, env=None):
    """Ratios of the first and second half of the airborne part."""
    seg = s["segments"]
    mid = 0.5 * (seg[0]["t_start_s"] + seg[-1]["t_end_s"])
    a = pooled_ratio(replay(massest, path, tmp, ["--to", f"{mid:.3f}"], env=env))
    b = pooled_ratio(replay(massest, path, tmp, ["--from", f"{mid:.3f}"], env=env))
    return mid, a, b


def flights_table(massest, data, tmp):
    rows = [
        "| file | modes | axis | s used | reference | ratio a (ivb pooled, 1/s) +- sd | rel. sd | segments pooled (chi2) | first half | second half | halves differ by | why nothing / note |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    mode = modes(data)
    zs = []
    summaries = {}
    for name in sorted(os.listdir(data)):
        if name == "README.md":
            continue
        path = os.path.join(data, name)
        s = replay(massest, path, tmp)
        summaries[name] = s
        e = headline(s)
        ratio = pooled_ratio(s)
        used = s["samples"]["used"]
        secs = f"{used / s['imu_rate_hz']:.0f}" if s.get("imu_rate_hz") and used else "0"
        if not ratio:
            why = f"`{s['status']}`: {s['note']}"
            for axis, r in sorted(e.get("no_ratio", {}).items()):
                why += f"; {axis}: {r}"
            rows.append(f"| `{name}` | {mode.get(name, '?')} | - | {secs} | {reference(s)} | - | - | - | - | - | - | {why} |")
            continue
        mid, a, b = halves(massest, path, s, tmp)
        for axis in AXES:
            r = ratio.get(axis)
            note = e.get("no_ratio", {}).get(axis, "")
            if r is None:
                rows.append(f"| `{name}` | {mode.get(name, '?')} | {axis} | {secs} | {reference(s)} | - | - | - | {fmt_ratio(a.get(axis))} | {fmt_ratio(b.get(axis))} | - | {note} |")
                continue
            diff = "-"
            if axis in a and axis in b:
                z = (a[axis][0] - b[axis][0]) / (a[axis][1] ** 2 + b[axis][1] ** 2) ** 0.5
                diff = f"{z:+.2f} sd"
                zs.append(z)
            rows.append(
                f"| `{name}` | {mode.get(name, '?')} | {axis} | {secs} | {reference(s)} | {fmt_ratio(r)} | {100 * r[1] / r[0]:.0f} % | {r[2]} ({r[3]:.1f} on {r[4]}) | {fmt_ratio(a.get(axis))} | {fmt_ratio(b.get(axis))} | {diff} | split at {mid:.1f} s |"
            )
    rows += ["", rms_line(zs)]
    return rows, summaries


def rms_line(zs):
    """The calibration of the sd on the halves: the rms of their z."""
    if not zs:
        return "No pair of halves both estimate an axis."
    rms = (sum(z * z for z in zs) / len(zs)) ** 0.5
    worst = max(zs, key=abs)
    return f"Halves, {len(zs)} pairs: rms z {rms:.2f} (1 if the sds are right), largest {worst:+.2f} sd, beyond 2 sd {sum(abs(z) > 2 for z in zs)}."


def best_rel_sd(s):
    r = pooled_ratio(s)
    return min((v[1] / v[0] for v in r.values()), default=float("inf"))


def calibration_table(massest, data, summaries, tmp):
    rows = [
        "| vehicle | calibrated on (assumed mass) | its lambda per axis (N s/m) | flight | mass kg +- sd (ivb) | rel. sd | notes |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for title, prefix, mass in GROUPS:
        names = sorted(n for n in summaries if n.startswith(prefix))
        ref = min(names, key=lambda n: best_rel_sd(summaries[n]))
        cal = os.path.join(tmp, "cal.json")
        r = run([massest, "calibrate", "--flight", f"{os.path.join(data, ref)}:{mass}", "--out", cal])
        if r.returncode != 0:
            rows.append(f"| {title} | `{ref}` ({mass} kg) | calibration failed: {r.stderr.strip()} | | | | |")
            continue
        with open(cal) as f:
            c = json.load(f)
        lam = ", ".join(f"{k} {v['lambda_ns_m']:.3f} +- {v['lambda_sd']:.3f}" for k, v in sorted(c["axes"].items()))
        for n in names:
            s = replay(massest, os.path.join(data, n), tmp, calibration=cal)
            m, sd = s.get("mass_kg"), s.get("mass_sd_kg")
            got = f"{m:.2f} +- {sd:.2f}" if m is not None else "-"
            rel = f"{100 * sd / m:.0f} %" if m else "-"
            note = "; ".join(s.get("notes", [])) or (s["note"] if m is None else "")
            if n == ref:
                note = "the calibration flight itself. " + note
            rows.append(f"| {title} | `{ref}` ({mass} kg) | {lam} | `{n}` | {got} | {rel} | {note} |")
        os.remove(cal)
    return rows


# the reference sources compared per flight (docs: "The reference by flight mode")
SOURCES = ("rcin", "att", "auto")


def pooled(massest, path, s, tmp, env):
    """Each segment replayed alone (--from/--to its span), the ratios of an
    axis pooled by inverse variance: a = sum(a_i / s_i^2) / sum(1 / s_i^2),
    sd = sum(1 / s_i^2)^-1/2, chi2 = sum((a_i - a)^2 / s_i^2) on n - 1
    degrees of freedom. Each replay starts 9 samples before its segment:
    a replay spends its first 8 samples measuring the IMU rate, and one
    started at the segment's own start put its blocks 8 samples later on
    a shifted grid and lost the segment's last block (docs: "Where the
    seconds go after a split")."""
    per = {axis: [] for axis in AXES}
    lead = 9.0 / s["imu_rate_hz"] if s.get("imu_rate_hz") else 0.0
    for seg in s["segments"]:
        start = seg["t_start_s"] - lead - 0.001
        extra = (["--from", f"{start:.3f}"] if start > 0 else []) + ["--to", f"{seg['t_end_s'] + 0.001:.3f}"]
        r = headline(replay(massest, path, tmp, extra, env=env)).get("ratio", {})
        for axis, v in r.items():
            per[axis].append(v)
    out = {}
    for axis, v in per.items():
        if v:
            w = sum(1 / sd**2 for _, sd in v)
            m = sum(a / sd**2 for a, sd in v) / w
            out[axis] = (m, w**-0.5, len(v), sum(((a - m) / sd) ** 2 for a, sd in v))
    return out


def best(ratios):
    """The axis of the smallest relative sd, as text."""
    r = [(v[1] / abs(v[0]), axis, v) for axis, v in ratios.items() if v[0]]
    if not r:
        return "-"
    rel, axis, v = min(r)
    extra = f", {v[2]} segments, chi2 {v[3]:.1f}" if len(v) > 2 and v[2] > 1 else ""
    if len(v) > 4 and v[2] > 1:
        extra += f" on {v[4]}"
    return f"{axis} {v[0]:.3f} +- {v[1]:.3f} ({100 * rel:.0f} %{extra})"


def sources_table(massest, data, tmp):
    rows = [
        "| file | reference | segments | last segment: best axis | the summary (segments since take-off pooled): best axis | since the last change, across flights: best axis | each segment replayed alone, pooled: best axis |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name in sorted(os.listdir(data)):
        if not name.upper().endswith(".BIN"):
            continue
        path = os.path.join(data, name)
        for src in SOURCES:
            env = {"MASSEST__INPUT__REFERENCE_SOURCE": src}
            s = replay(massest, path, tmp, env=env)
            last = headline(s).get("ratio", {})
            rows.append(
                f"| `{name}` | `{src}` | {len(s['segments'])} | {best(last)} | {best(pooled_ratio(s))} | {best(pooled_ratio(s, 'since_change'))} | {best(pooled(massest, path, s, tmp, env))} |"
            )
    return rows


def default_against_auto(massest, data, tmp):
    """The summary's best axis on every log with the default reference,
    with `auto`, and with `auto` and the instrument model refitted once
    more (`estimator.instrument_refits` 4); the halves of each `auto`
    setting, and the alerts of all three."""
    rows = [
        "| file | default: the summary's best axis | `auto`: the summary's best axis | `auto`: since the last change, across flights | `auto`, 4 instrument refits: the summary's best axis | `auto`, 4 refits: since the last change |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    env = {"MASSEST__INPUT__REFERENCE_SOURCE": "auto"}
    env4 = {**env, "MASSEST__ESTIMATOR__INSTRUMENT_REFITS": "4"}
    zs, zs4, alerts = [], [], 0
    for name in sorted(os.listdir(data)):
        if name == "README.md":
            continue
        path = os.path.join(data, name)
        d = replay(massest, path, tmp)
        s = replay(massest, path, tmp, env=env)
        s4 = replay(massest, path, tmp, env=env4)
        alerts += sum(len(x.get("alerts") or []) for x in (d, s, s4))
        rows.append(
            f"| `{name}` | {best(pooled_ratio(d))} | {best(pooled_ratio(s))} | {best(pooled_ratio(s, 'since_change'))} "
            f"| {best(pooled_ratio(s4))} | {best(pooled_ratio(s4, 'since_change'))} |"
        )
        for summary, e, out in ((s, env, zs), (s4, env4, zs4)):
            if pooled_ratio(summary) and summary["segments"]:
                _, a, b = halves(massest, path, summary, tmp, e)
                out += [(a[k][0] - b[k][0]) / (a[k][1] ** 2 + b[k][1] ** 2) ** 0.5 for k in a if k in b]
    rows += [
        "",
        "Under `auto`: " + rms_line(zs),
        "",
        "Under `auto` with 4 instrument refits: " + rms_line(zs4),
        "",
        f"Alerts over the three settings and sixteen logs: {alerts}.",
    ]
    return rows


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--massest", default=os.path.join(ROOT, "target", "release", "massest"))
    p.add_argument("--data", default=os.path.join(ROOT, "..", "shared", "data", "real-flight-logs"))
    p.add_argument("--doc", default=os.path.join(HERE, "real-flights.md"))
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        flights, summaries = flights_table(a.massest, a.data, tmp)
        cals = calibration_table(a.massest, a.data, summaries, tmp)
        sources = sources_table(a.massest, a.data, tmp)
        against = default_against_auto(a.massest, a.data, tmp)
    text = "\n".join(
        [
            "<!-- generated -->",
            "",
            "### Per log and axis",
            "",
            *flights,
            "",
            "### Calibrated on one flight of a vehicle",
            "",
            *cals,
            "",
            "### The reference by flight mode (DataFlash logs)",
            "",
            *sources,
            "",
            "### The default reference against `auto`, all sixteen",
            "",
            *against,
            "",
            "<!-- end generated -->",
        ]
    )
    with open(a.doc) as f:
        doc = f.read()
    start, end = doc.index("<!-- generated -->"), doc.index("<!-- end generated -->") + len("<!-- end generated -->")
    with open(a.doc, "w") as f:
        f.write(doc[:start] + text + doc[end:])


if __name__ == "__main__":
    main()
