#!/usr/bin/env bash
# A live server's /metrics, checked by Prometheus's own linter:
#
#   scripts/check_metrics.sh [TELAR_BIN]
#
# Starts `telar serve` (TELAR_BIN, default target/debug/telar) on a free
# port with a fresh data directory, puts a short load on it (a realtime
# session that steps, a batch session run to its end, reads, a 404, a 422),
# then reads /metrics and runs `promtool check metrics` (Debian's
# `prometheus` package) on it, and checks that the HTTP and step duration
# histograms and telar_build_info are there with observations.
set -euo pipefail

bin="${1:-${TELAR_BIN:-target/debug/telar}}"
command -v promtool >/dev/null || { echo "check_metrics.sh: promtool is required (apt install prometheus)" >&2; exit 2; }
[[ -x "$bin" ]] || { echo "check_metrics.sh: no server binary at $bin" >&2; exit 2; }

tmp="$(mktemp -d)"
port="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
base="http://127.0.0.1:$port"
"$bin" serve --addr "127.0.0.1:$port" --data-dir "$tmp/data" >"$tmp/server.log" 2>&1 &
server=$!
trap 'kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; rm -rf "$tmp"' EXIT
for _ in $(seq 100); do
    curl -fsS "$base/healthz" >/dev/null 2>&1 && break
    sleep 0.1
done
curl -fsS "$base/healthz" >/dev/null || { cat "$tmp/server.log" >&2; echo "check_metrics.sh: the server did not start" >&2; exit 1; }

spec() { # $1: duration in seconds
    cat <<EOF
{"version": 1,
 "grid": {"nx": 8, "ny": 8, "spacing": 0.1, "orientation": "vertical"},
 "springs": {"topology": 8, "stiffness": 500}, "damping": 0.5,
 "pins": {"preset": "top_edge"},
 "integrator": {"method": "beeman", "dt": 0.001},
 "run": {"duration": $1, "record_interval": 0.01}}
EOF
}
post() { curl -sS -o "$tmp/body" -w '%{http_code}' -H 'content-type: application/json' -X POST "$base$1" -d "$2"; }

code="$(post /api/v1/sessions "{\"spec\": $(spec 100)}")"
[[ $code == 201 ]] || { cat "$tmp/body" >&2; echo "check_metrics.sh: create answered $code" >&2; exit 1; }
live="$(python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["id"])' "$tmp/body")"
code="$(post /api/v1/sessions "{\"mode\": \"batch\", \"spec\": $(spec 0.2)}")"
[[ $code == 201 ]] || { cat "$tmp/body" >&2; echo "check_metrics.sh: create (batch) answered $code" >&2; exit 1; }
code="$(post /api/v1/sessions '{"spec": {"version": 1, "grid": {"nx": 0}}}')"
[[ $code == 422 ]] || { echo "check_metrics.sh: a bad spec answered $code, not 422" >&2; exit 1; }
[[ "$(curl -s -o /dev/null -w '%{http_code}' "$base/api/v1/sessions/nope")" == 404 ]]
for _ in $(seq 20); do
    curl -fsS "$base/api/v1/sessions/$live" >/dev/null
    curl -fsS "$base/api/v1/sessions" >/dev/null
    sleep 0.05
done

curl -fsS "$base/metrics" >"$tmp/metrics"
echo "== promtool check metrics ($(wc -l <"$tmp/metrics") lines)"
promtool check metrics <"$tmp/metrics"

# Observations, not only the families' names.
count() { awk -v n="$1" '$1 ~ "^"n"(\\{|$)" { s += $2 } END { print s + 0 }' "$tmp/metrics"; }
for h in http_server_request_duration_seconds_count telar_step_duration_seconds_count; do
    n="$(count "$h")"
    echo "$h: $n"
    awk -v n="$n" 'BEGIN { exit !(n > 0) }' || { echo "check_metrics.sh: $h has no observations" >&2; exit 1; }
done
grep -E '^telar_build_info\{.*version="[^"]+".*\} 1$' "$tmp/metrics" || { echo "check_metrics.sh: no telar_build_info" >&2; exit 1; }
grep -q "^# TYPE http_server_request_duration_seconds histogram$" "$tmp/metrics"
grep -q "^# TYPE telar_step_duration_seconds histogram$" "$tmp/metrics"
echo "check_metrics.sh: ok"
