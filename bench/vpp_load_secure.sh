#!/usr/bin/env bash
# The VPP server's load tests with TLS and with the durable state, each against plaintext in
# the same sitting (docs/benchmarks.md, "The secure server under load"). Starts
# `packetgrid vpp-server` on loopback in each configuration, runs bench/vpp_load against it
# and prints one JSON line per run, prefixed by the configuration's name and the load; the
# configurations take turns for ROUNDS rounds (default 3) so that a noisy spell of the
# machine does not land on one of them, and tools/summarize_load.py gives the medians.
#
#   bench/vpp_load_secure.sh [BUILD_DIR] > runs.txt     (default build)
#   /usr/bin/python3 tools/summarize_load.py runs.txt
#
# The TLS certificate comes from a CA made here by the openssl command, for this run only.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${1:-build}/bin
SECONDS_PER_RUN=${SECONDS_PER_RUN:-8}
ROUNDS=${ROUNDS:-3}
CONFIGS=${CONFIGS:-plain tls state tls+state}
LOADS=${LOADS:-batched per-device-closed per-device-10k}
PORT=${PORT:-8796}
work=$(mktemp -d)
server=""
cleanup() {
    [[ -n "$server" ]] && kill "$server" 2>/dev/null && wait "$server" 2>/dev/null
    rm -rf "$work"
}
trap cleanup EXIT

ec=(-newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes)
openssl req -x509 "${ec[@]}" -keyout "$work/ca.key" -out "$work/ca.pem" -days 1 \
    -subj /CN=packetgrid-bench-ca 2>/dev/null
openssl req "${ec[@]}" -keyout "$work/server.key" -out "$work/server.csr" \
    -subj /CN=localhost 2>/dev/null
printf 'subjectAltName=IP:127.0.0.1,DNS:localhost\n' >"$work/san.ext"
openssl x509 -req -in "$work/server.csr" -CA "$work/ca.pem" -CAkey "$work/ca.key" \
    -CAcreateserial -out "$work/server.pem" -days 1 -extfile "$work/san.ext" 2>/dev/null

start_server() {
    local args=()
    [[ $1 == *tls* ]] && args+=(--tls-cert "$work/server.pem" --tls-key "$work/server.key")
    [[ $1 == *state* ]] && rm -f "$work/state.db"* && args+=(--state "$work/state.db")
    # No scenario: one VPP with the predictive rule. Limits lifted so that the load, not a
    # limit, is what is measured.
    "$BIN/packetgrid" vpp-server --port "$PORT" --open-devices --max-rate 1e7 \
        --max-device-rate 1e6 "${args[@]}" >"$work/server.log" 2>&1 &
    server=$!
    for _ in $(seq 100); do
        (exec 3<>"/dev/tcp/127.0.0.1/$PORT") 2>/dev/null && return 0
        sleep 0.1
    done
    echo "the server did not start:" >&2
    cat "$work/server.log" >&2
    exit 1
}
stop_server() {
    kill "$server"
    wait "$server" 2>/dev/null || true
    server=""
}

for round in $(seq "$ROUNDS"); do
    for config in $CONFIGS; do
        start_server "$config"
        tls=()
        [[ $config == *tls* ]] && tls=(--tls-ca "$work/ca.pem")
        load=("$BIN/vpp_load" --port "$PORT" --seconds "$SECONDS_PER_RUN" "${tls[@]}")
        for name in $LOADS; do
            case $name in
                batched) args=(--mode batched --connections 2 --devices 20000 --window 2) ;;
                per-device-closed) args=(--mode per-device --connections 1000 --rate 0) ;;
                per-device-10k) args=(--mode per-device --connections 1000 --rate 10000) ;;
                *) echo "unknown load $name" >&2; exit 2 ;;
            esac
            echo "$config $name $("${load[@]}" "${args[@]}")"
        done
        stop_server
    done
    echo "round $round done" >&2
done
