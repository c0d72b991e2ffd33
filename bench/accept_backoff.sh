#!/usr/bin/env bash
# The VPP server out of file descriptors, measured: `vpp-server` limited to 64 descriptors,
# 100 connections held open against it for HOLD_S seconds (default 3), and the CPU time it
# spends meanwhile (utime + stime from /proc). Its accept loop backs off (a retry every
# 100 ms): the CPU should stay far under a second; a loop that spins takes a core. The test
# (VppServerSecurity.OutOfDescriptorsTheServerBacksOffAndRecovers) checks the back-off as a
# count of accept errors; the CPU it costs is measured here.
#
#     bench/accept_backoff.sh [build/bin/packetgrid]
set -euo pipefail
bin="${1:-$(dirname "$0")/../build/bin/packetgrid}"
hold_s="${HOLD_S:-3}"
log="$(mktemp)"
trap 'kill "$pid" 2>/dev/null || true; rm -f "$log"' EXIT
(ulimit -n 64 && exec "$bin" vpp-server --open-devices --port 0) >/dev/null 2>"$log" &
pid=$!
port=""
for _ in $(seq 1 600); do
    port="$(sed -n 's/.*listening on http:\/\/[^ ]*:\([0-9]*\).*/\1/p' "$log")"
    [ -n "$port" ] && break
    sleep 0.05
done
[ -n "$port" ] || { echo "the server did not start:"; cat "$log"; exit 1; }
cpu_s() {  # fields 14 and 15 of /proc/PID/stat, after the command name's parenthesis
    local stat ticks
    stat="$(cat /proc/"$pid"/stat)"
    stat="${stat##*) }"
    read -r -a f <<<"$stat"
    ticks=$((f[11] + f[12]))
    echo "scale=3; $ticks / $(getconf CLK_TCK)" | bc
}
fds=()
for _ in $(seq 1 100); do
    exec {fd}<>"/dev/tcp/127.0.0.1/$port"
    fds+=("$fd")
done
before="$(cpu_s)"
sleep "$hold_s"
after="$(cpu_s)"
for fd in "${fds[@]}"; do exec {fd}>&-; done
echo "vpp-server at 64 descriptors, 100 connections held ${hold_s} s: CPU $(echo "$after - $before" | bc) s"
