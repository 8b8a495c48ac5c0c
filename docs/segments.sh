#!/bin/bash
# The segment and change-detection targets of docs/results.md, decided by
# `massest replay` over logs written by `massest simulate`.
#
#   docs/segments.sh [CASE...]     cases: detect1 detect2 quiet90 quiet600 mismatch paper
#
# Runs in a scratch directory (WORK, default a new mktemp -d) with the
# release binary (M, default target/release/massest); prints one table per
# case. N scales the flight counts for a quick look (N=0.25).
set -euo pipefail
M=${M:-$(cd "$(dirname "$0")/.." && pwd)/target/release/massest}
WORK=${WORK:-$(mktemp -d)}
N=${N:-1}
cd "$WORK"
export MASSEST__ALERTS__MAX_MASS_KG=0.55 MASSEST__ALERTS__PAYLOAD_STEP_KG=0.04
count() { python3 -c "import math,sys; print(max(1, math.ceil($1 * $N)))"; }
cases=${*:-detect1 detect2 quiet90 quiet600 mismatch paper}

# the aggregator: every summary with its truth sidecar
cat > agg.py <<'PY'
import json, sys, statistics as st
mode, files = sys.argv[1], sys.argv[2:]
rows = []
for f in files:
    s = json.load(open(f))
    truth = json.load(open(s["file"] + ".json"))
    rows.append((s, truth))
def first(s, sev):
    t = [a["t_s"] for a in s["alerts"] if a["severity"] == sev]
    return t[0] if t else None
if mode == "detect":
    warn, land, early = [], [], 0
    for s, t in rows:
        at = t["payload"]["at_log_s"]
        early += sum(1 for a in s["alerts"] if a["t_s"] < at and a["severity"] != "INFO")
        w, l = first(s, "WARNING"), first(s, "CRITICAL")
        if w is not None: warn.append(w - at)
        if l is not None: land.append(l - at)
    n = len(rows)
    def d(v): return f"{len(v)}/{n}, median {st.median(v):.1f} s, worst {max(v):.1f} s" if v else f"0/{n}"
    print(f"  payload warning: {d(warn)}")
    print(f"  LAND NOW:        {d(land)}")
    print(f"  alerts before the pick-up: {early}")
    ch = [c for s, _ in rows for c in s["changes"]]
    if ch:
        loc = [c["t_s"] - t["payload"]["at_log_s"] for s, t in rows for c in s["changes"][:1]]
        print(f"  change time error: median {st.median(loc):+.1f} s, |worst| {max(abs(x) for x in loc):.1f} s")
else:
    alerts = sum(1 for s, _ in rows for a in s["alerts"] if a["severity"] != "INFO")
    changes = sum(len(s["changes"]) for s, _ in rows)
    errs, z = [], []
    for s, t in rows:
        if s["mass_kg"] is None: continue
        e = s["mass_kg"] - t["final_mass_kg"]
        errs.append(e); z.append(e / s["mass_sd_kg"])
    n = len(rows)
    print(f"  flights {n}, alerts {alerts}, changes {changes}")
    if errs:
        rmse = (sum(e * e for e in errs) / len(errs)) ** 0.5
        cov = sum(1 for v in z if abs(v) <= 1.96) / len(z)
        print(f"  mass RMSE {1000 * rmse:.1f} g, mean error {1000 * st.mean(errs):+.1f} g, "
              f"stated sd {1000 * st.mean(s['mass_sd_kg'] for s, _ in rows if s['mass_sd_kg']):.1f} g")
        print(f"  95 % interval covers the truth in {100 * cov:.0f} % of flights, worst |error| / sd {max(abs(v) for v in z):.2f}")
PY

calibrate3() { # axes, name: three 90 s flights at 0.455 kg
  for k in 1 2 3; do $M simulate --mass 0.455 --duration 90 --axes "$1" --seed $((900 + k)) --out "cal-$2-$k.tlog" > /dev/null; done
  $M calibrate --flight "cal-$2-1.tlog:0.455" --flight "cal-$2-2.tlog:0.455" --flight "cal-$2-3.tlog:0.455" \
    --drag-exponent 0 --out "cal-$2.json" > /dev/null
}

detect() { # axes, payload kg, name
  local n; n=$(count 20)
  for k in $(seq 1 "$n"); do
    $M simulate --mass 0.455 --duration 90 --axes "$1" --payload-at 45 --payload-kg "$2" --seed "$k" --out "$3-$k.tlog" > /dev/null
    $M replay "$3-$k.tlog" --calibration "cal-$1.json" --summary-json "$3-$k.sum.json" > /dev/null
  done
  python3 agg.py detect "$3"-*.sum.json
}

quiet() { # duration, count, name
  local n; n=$(count "$2")
  for k in $(seq 1 "$n"); do
    $M simulate --mass 0.455 --duration "$1" --seed $((5000 + k)) --out "$3-$k.tlog" > /dev/null
    $M replay "$3-$k.tlog" --calibration cal-roll.json --summary-json "$3-$k.sum.json" > /dev/null
  done
  python3 agg.py accuracy "$3"-*.sum.json
}

for c in $cases; do
  case $c in
    detect1)
      calibrate3 roll roll
      echo "detect1: one axis, +127 g at 45 s of 90 s"; detect roll 0.127 d127
      echo "detect1: one axis, +55 g at 45 s of 90 s"; detect roll 0.055 d55 ;;
    detect2)
      calibrate3 both both
      echo "detect2: two axes, +55 g at 45 s of 90 s"; detect both 0.055 e55 ;;
    quiet90)
      [ -f cal-roll.json ] || calibrate3 roll roll
      echo "quiet90: unchanged 90 s flights"; quiet 90 100 q90 ;;
    quiet600)
      [ -f cal-roll.json ] || calibrate3 roll roll
      echo "quiet600: unchanged 10-minute flights"; quiet 600 20 q600 ;;
    mismatch)
      # the mismatch vehicle (rotor drag on thrust, body drag, gusts, climb) with gamma 0.5
      # each calibration flight its own seed: on one seed both share their
      # gusts and noise, their errors alike, which the law's fit takes as independent
      seed=77
      for m in 0.455 0.582; do
        $M simulate --mass $m --duration 90 --mismatch --drag-exponent 0.5 --seed $seed --out "mm-cal-$m.tlog" > /dev/null
        seed=$((seed + 1))
      done
      $M calibrate --flight mm-cal-0.455.tlog:0.455 --flight mm-cal-0.582.tlog:0.582 --out cal-mm.json > /dev/null
      n=$(count 100)
      for k in $(seq 1 "$n"); do
        $M simulate --mass 0.510 --duration 90 --mismatch --drag-exponent 0.5 --seed $((7000 + k)) --out "mm-$k.tlog" > /dev/null
        $M replay "mm-$k.tlog" --calibration cal-mm.json --summary-json "mm-$k.sum.json" > /dev/null
      done
      echo "mismatch: unchanged 0.510 kg flights, law fitted on 0.455 and 0.582 kg"
      python3 agg.py accuracy mm-*.sum.json ;;
    paper)
      # 55 s paper flights: a calibration flight at m_ref and a flight at m_c per run and pair
      n=$(count 100)
      for k in $(seq 1 "$n"); do
        for m in 0.455 0.510 0.582; do
          $M simulate --mass $m --duration 55 --seed $((10000 + 10 * k)) --ground-s 5 --out "p-$k-$m.tlog" > /dev/null
          # a calibration flight in which the change test (at its configured
          # false-alarm rate) sees a change is refused: counted, and skipped
          if ! $M calibrate --flight "p-$k-$m.tlog:$m" --drag-exponent 0 --out "p-cal-$k-$m.json" > /dev/null 2> "p-cal-$k-$m.err"; then
            echo "paper: calibration refused: $(cat "p-cal-$k-$m.err")"
          fi
          $M simulate --mass $m --duration 55 --seed $((10000 + 10 * k + 5)) --out "pc-$k-$m.tlog" > /dev/null
        done
        for r in 0.455 0.510 0.582; do for m in 0.455 0.510 0.582; do
          [ $r = $m ] && continue
          [ -f "p-cal-$k-$r.json" ] || continue
          $M replay "pc-$k-$m.tlog" --calibration "p-cal-$k-$r.json" --summary-json "pp-$r-$m-$k.sum.json" > /dev/null
        done; done
      done
      for r in 0.455 0.510 0.582; do for m in 0.455 0.510 0.582; do
        [ $r = $m ] && continue
        echo "paper: $r -> $m kg, 55 s flights"; python3 agg.py accuracy pp-$r-$m-*.sum.json
      done; done ;;
    *) echo "unknown case $c" >&2; exit 2 ;;
  esac
done
