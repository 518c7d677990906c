#!/usr/bin/env bash
# Replay speed beside the original's wall time: a realtime session of an
# N x N cloth (speed S) driven for a few seconds with wind, drag and pause,
# then `telar replay` of it, best of 3, on 1 and 2 threads. A measurement,
# not a test.
#
#   cargo build --release && scripts/replay_bench.sh [N] [SPEED] [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
N=${1:-64}
SPEED=${2:-1}
SECONDS_=${3:-5}
BIN=${TELAR_BIN:-target/release/telar}
DATA=$(mktemp -d)
PORT=${PORT:-18181}
trap 'kill "$PID" 2>/dev/null || true; rm -rf "$DATA"' EXIT
"$BIN" serve --addr "127.0.0.1:$PORT" --data-dir "$DATA" 2>/dev/null &
PID=$!
for _ in $(seq 50); do curl -sf "http://127.0.0.1:$PORT/healthz" >/dev/null && break; sleep 0.1; done
B="http://127.0.0.1:$PORT/api/v1/sessions"
SPEC="{\"version\":1,\"grid\":{\"nx\":$N,\"ny\":$N,\"spacing\":0.02,\"orientation\":\"vertical\"},\"springs\":{\"topology\":8,\"stiffness\":2000},\"damping\":0.5,\"pins\":{\"preset\":\"top_edge\"},\"wind\":{\"velocity\":[0,0,1],\"viscosity\":0.01},\"integrator\":{\"method\":\"beeman\",\"dt\":1e-3},\"run\":{\"duration\":100,\"record_interval\":0.01}}"
ID=$(curl -sf -XPOST "$B" -H 'content-type: application/json' -d "{\"spec\":$SPEC,\"speed\":$SPEED,\"fps\":30}" | sed 's/.*"id":"\([^"]*\)".*/\1/')
step() { sleep "$(echo "$SECONDS_ / 4" | bc -l)"; }
step; curl -sf -XPUT "$B/$ID/wind" -H 'content-type: application/json' -d '{"velocity":[2,0,1]}' >/dev/null
step; curl -sf -XPOST "$B/$ID/drag" -H 'content-type: application/json' -d "{\"i\":$((N/2)),\"j\":$((N/2)),\"target\":[0.3,-0.3,0.3]}" >/dev/null
curl -sf -XPOST "$B/$ID/pause" -H 'content-type: application/json' -d '{}' >/dev/null
curl -sf -XPOST "$B/$ID/resume" -H 'content-type: application/json' -d '{}' >/dev/null
step; step
curl -sf -XDELETE "$B/$ID" >/dev/null
kill "$PID"; wait "$PID" 2>/dev/null || true
echo "session $ID: $N x $N, speed $SPEED, about $SECONDS_ s of wall time"
for threads in 1 2; do
  for _ in 1 2 3; do echo "threads $threads: $("$BIN" replay "$ID" --data-dir "$DATA" --threads "$threads" | tr "\n" " ")"; done
done
