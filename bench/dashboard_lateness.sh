#!/usr/bin/env bash
# Whether an open dashboard costs the real-time run anything (docs/benchmarks.md, "The
# dashboard"): `packetgrid hil` of paper-mpc at real time (10,500 emulated devices, 10 ms grid
# frames) for DURATION_S, once alone and once with one dashboard open in headless Chromium
# (bench/dashboard_viewer.mjs) for the whole run. Prints a markdown row per run: the grid's
# frame lateness (its pacer) and overruns, and request-to-grant as the devices see it.
#
#   bench/dashboard_lateness.sh [BUILD_DIR]        (DURATION_S=300 MODES="alone dashboard")
#
# VIEWER_NICE=19 runs the browser at the lowest CPU priority, as if it ran on the operator's
# own machine rather than on the simulator's two cores.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${1:-build}/bin/packetgrid
DURATION_S=${DURATION_S:-300}
MODES=${MODES:-alone dashboard}
VIEWER_NICE=${VIEWER_NICE:-0}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo "| run | frames | overruns | lateness p50 / p99 / max ms | request to grant p50 / p99 ms | dashboard samples |"
echo "| --- | --- | --- | --- | --- | --- |"
for mode in $MODES; do
    port=$((18800 + RANDOM % 1000))
    "$BIN" hil scenarios/paper-mpc.toml --speed 1 --set "duration_s=$DURATION_S" -q \
        --server-port "$port" --operator-token-file "$work/op-$mode.token" \
        --out "$work/$mode" 2> "$work/$mode.log" &
    hil=$!
    viewer=""
    samples=""
    if [[ $mode == dashboard ]]; then
        while [[ ! -s "$work/op-$mode.token" ]]; do sleep 0.2; done
        nice -n "$VIEWER_NICE" node bench/dashboard_viewer.mjs "http://127.0.0.1:$port/" "$work/op-$mode.token" \
            > "$work/viewer.out" &
        viewer=$!
    fi
    wait "$hil"
    if [[ -n $viewer ]]; then
        kill -TERM "$viewer"
        wait "$viewer" || true
        samples=$(/usr/bin/python3 -c 'import json,sys; print(json.loads(open(sys.argv[1]).read().split("\n")[0])["grid_samples"])' "$work/viewer.out")
    fi
    /usr/bin/python3 - "$work/$mode/summary.json" "$mode" "$samples" <<'PY'
import json, sys
s = json.load(open(sys.argv[1])); r = s["realtime"]; n = s["net"]
print(f"| {sys.argv[2]} | {r['frames']} | {r['overruns']} | {r['lateness_p50_ms']:.2f} / "
      f"{r['lateness_p99_ms']:.2f} / {r['lateness_max_ms']:.1f} | "
      f"{n.get('request_to_grant_p50_ms', 0):.0f} / {n.get('request_to_grant_p99_ms', 0):.0f} | {sys.argv[3]} |")
PY
done
