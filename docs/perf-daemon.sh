#!/bin/bash
# CPU and memory of the daemon fed 200 Hz RAW_IMU + 50 Hz RC_CHANNELS in
# real time by the simulated vehicle (examples/vehicle.rs) over loopback
# UDP (docs/performance.md), with the thrust channel's streams as an
# ArduCopter sends them once asked (SERVO_OUTPUT_RAW at 25 Hz, SYS_STATUS
# and BATTERY_STATUS at 5 Hz, PARAM_VALUE answers). Run from the
# repository root after `cargo build --release && cargo build --release
# --examples`; it works in a temporary directory.
#   THRUST=1     the daemon with estimator.thrust_channel = true
#   NO_STREAMS=1 the vehicle without the thrust channel's messages (the load before them)
set -euo pipefail
ROOT=$(pwd)
M=${M:-$ROOT/target/release/massest}
V=${V:-$ROOT/target/release/examples/vehicle}
PORT=${PORT:-14601}
W=$(mktemp -d)
cd "$W"
$M simulate --mass 0.455 --axes both --seed 11 --out ref.tlog > /dev/null
$M calibrate --flight ref.tlog:0.455 --out cal.json > /dev/null
THRUST_ON=$([ "${THRUST:-0}" = 1 ] && echo true || echo false)
VFLAGS=$([ "${NO_STREAMS:-0}" = 1 ] && echo --no-thrust || true)
echo "thrust channel: $THRUST_ON; vehicle flags: ${VFLAGS:-none}; load average at start: $(cut -d' ' -f1-3 /proc/loadavg)"
MASSEST__ESTIMATOR__THRUST_CHANNEL=$THRUST_ON $M run --connect udpin:127.0.0.1:$PORT --calibration cal.json --status-file status.json 2> daemon.log &
D=$!
sleep 1
$V --connect udpout:127.0.0.1:$PORT --speed 1 --duration 120 --mass 0.455 --payload-at 60 --payload-kg 0.127 $VFLAGS > vehicle.log &
P=$!
sleep 25
read -r _ _ _ _ _ _ _ _ _ _ _ _ _ u1 s1 _ < /proc/$D/stat
t1=$(date +%s.%N)
sleep 60
read -r _ _ _ _ _ _ _ _ _ _ _ _ _ u2 s2 _ < /proc/$D/stat
t2=$(date +%s.%N)
hz=$(getconf CLK_TCK)
python3 -c "print('cpu %% of one core over 60 s of flight: %.3f' % (100.0*(($u2+$s2)-($u1+$s1))/$hz/($t2-$t1)))"
echo "load average at the end of the 60 s: $(cut -d' ' -f1-3 /proc/loadavg)"
grep -E "VmRSS|VmHWM" /proc/$D/status
# context switches of the daemon's threads over the run so far
for t in /proc/$D/task/*; do echo "thread $(cat $t/comm): $(grep -E '^(voluntary|nonvoluntary)_ctxt_switches' $t/status | tr '\n' ' ')"; done
wait $P
sleep 2
kill -TERM $D
wait $D && echo "daemon exit status 0"
python3 -c "import json; s=json.load(open('status.json')); print(s['messages'], s['samples']['used'], s['samples']['queue_drops'], {k: s[k] for k in ['alerts','alert_delay_ms_last','alert_delay_ms_max','imu_rate_hz','calibrated','thrust_channel','last_change']}, [a['text'] for a in s['recent_alerts']][:3])"
cd "$ROOT" && rm -rf "$W"
