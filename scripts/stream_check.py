"""Create a session on a running telar server and read frames from its stream.

    TELAR_TOKEN=... python3 scripts/stream_check.py http://127.0.0.1:18090 [FRAMES]

With TELAR_TOKEN set (a server with --auth tokens) the requests carry it
as a bearer token, and the stream is opened with a ticket, as a browser
does. Exits 0 once FRAMES (default 5) binary frames have arrived whose
header is right (magic "TLRF", version 1, 64 particles) and whose steps
increase; otherwise says what was wrong and exits 1. Needs the
`websockets` package.
"""

import json
import os
import struct
import sys
import urllib.request

from websockets.sync.client import connect

SPEC = {
    "mode": "realtime",
    "fps": 30,
    "spec": {
        "version": 1,
        "grid": {"nx": 8, "ny": 8, "spacing": 0.1, "orientation": "vertical"},
        "springs": {"topology": 8, "stiffness": 500},
        "damping": 0.5,
        "pins": {"preset": "top_edge"},
        "integrator": {"method": "beeman", "dt": 1e-3},
        "run": {"duration": 10.0, "record_interval": 0.01},
    },
}


def fail(msg):
    print(f"stream_check: {msg}", file=sys.stderr)
    sys.exit(1)


def main():
    base = sys.argv[1].rstrip("/")
    want = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    token = os.environ.get("TELAR_TOKEN")
    headers = {"Content-Type": "application/json"}
    if token:
        headers["Authorization"] = f"Bearer {token}"

    def post(path, body):
        req = urllib.request.Request(
            f"{base}{path}", data=json.dumps(body).encode(), headers=headers, method="POST"
        )
        with urllib.request.urlopen(req, timeout=10) as r:
            if r.status != 201:
                fail(f"POST {path} answered {r.status}")
            return json.load(r)

    session = post("/api/v1/sessions", SPEC)
    stream = session["stream"]
    if token:
        stream = post(f"/api/v1/sessions/{session['id']}/ticket", {})["stream"]
    ws_url = base.replace("http://", "ws://", 1) + stream
    steps = []
    with connect(ws_url, open_timeout=10) as ws:
        while len(steps) < want:
            msg = ws.recv(timeout=10)
            if isinstance(msg, str):
                continue
            magic, version, _fields, step, _time, n = struct.unpack_from("<4sHHQdI", msg)
            if magic != b"TLRF" or version != 1 or n != 64:
                fail(f"bad frame header: {magic!r} version {version}, {n} particles")
            if steps and step <= steps[-1]:
                fail(f"steps do not increase: {steps[-1]} then {step}")
            steps.append(step)
    print(f"stream_check: session {session['id']}, {want} frames, steps {steps}")


if __name__ == "__main__":
    main()
