#!/usr/bin/env bash
# The sharded VPP's capacity (docs/benchmarks.md, "The sharded VPP, a million devices"): the
# fleet-tracking scenario with DEVICES emulated devices (95 % water heaters, 5 % batteries,
# batched over 2 connections per shard) at a 2 s request period, run in-process and then
# through `packetgrid hil --lockstep` with 1, 2 and 4 shards (a local nats-server each time),
# each run's timeseries checked against the in-process one. Prints one markdown table row per
# run: the grid process's stepping wall time, steps per second against real time, the
# aggregator's step completion latency (a step's cutoff to the next step's close: the
# devices ran it, every shard reported it), and the broker's messages per second.
#
#   bench/scale_out.sh [BUILD_DIR]        (DEVICES=1000000 DURATION_S=60 SHARDS="1 2 4")
#
# The burn-in is cut to 1 h so that the three burn-ins (emulator, aggregator, in-process)
# take seconds; it is not part of any figure.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${1:-build}/bin/packetgrid
DEVICES=${DEVICES:-1000000}
DURATION_S=${DURATION_S:-60}
SHARDS=${SHARDS:-1 2 4}
batteries=$((DEVICES / 20))
sets=(--set "duration_s=$DURATION_S" --set "vpp[0].burn_in_h=1"
      --set "vpp[0].devices[0].count=$((DEVICES - batteries))"
      --set "vpp[0].devices[1].count=$batteries")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
scenario=scenarios/fleet-tracking.toml
py=/usr/bin/python3

"$BIN" run "$scenario" --out "$work/run" -q "${sets[@]}"
echo "| layout | devices | stepping wall s | x real time | step completion p50 / p99 ms | broker msg/s | timeseries = run |"
echo "| --- | --- | --- | --- | --- | --- | --- |"
$py - "$work/run/summary.json" "$DEVICES" "$DURATION_S" <<'PY'
import json, sys
s = json.load(open(sys.argv[1])); d = float(sys.argv[3])
w = s["wall_s"] - s["burn_in_wall_s"]
print(f"| in-process | {sys.argv[2]} | {w:.1f} | {d / w:.2f} | | | |")
PY
for n in $SHARDS; do
    "$BIN" hil "$scenario" --lockstep --shards "$n" --out "$work/s$n" -q "${sets[@]}"
    same=no
    cmp -s "$work/run/timeseries.csv" "$work/s$n/timeseries.csv" && same=yes
    $py - "$work/s$n/summary.json" "$DEVICES" "$DURATION_S" "$n" "$same" <<'PY'
import json, sys
s = json.load(open(sys.argv[1])); d = float(sys.argv[3]); net = s["net"]; a = net["aggregator"]
w = s["wall_s"]  # the grid process steps in lockstep: its wall time is the run's
b = a["broker"]
rate = (b["messages_in"] + b["messages_out"]) / w
print(f"| {sys.argv[4]} shard(s) | {sys.argv[2]} | {w:.1f} | {d / w:.2f} | "
      f"{a['step_completion_p50_ms']:.0f} / {a['step_completion_p99_ms']:.0f} | {rate:.1f} | {sys.argv[5]} |")
PY
done
