#!/usr/bin/env python3
"""Property-based fuzzing of the REST API against a live `telar serve`.

Starts `telar serve` itself (the binary in `$TELAR_BIN`, by default
`target/debug/telar`) on a free port with a fresh data directory, runs
schemathesis against `api/openapi.yaml` and checks that every answer is
what the document says: no 5xx, a documented status code, the documented
content type, headers and body schema, and that requests the document
calls invalid are refused. It runs twice:

* `open`: the server as it starts by default (`--auth none`), every route
  open;
* `tokens`: `--auth tokens` with the default rate limit; schemathesis sends
  `Authorization: Bearer` with a token made by `telar token create` (with
  quotas, so that `quota_exceeded` can happen), and also checks that a
  request without a valid token is refused (`ignored_auth`).

The run is bounded: every mode has a time budget (schemathesis
`--max-time`, and a hard timeout around it) and at most `--max-examples`
cases per operation in each pass. Generated specs cannot make the server
busy for long: the server is started with small limits (see
`SERVER_LIMITS`) and a janitor deletes every session and cancels every
study the fuzzer made a few seconds after it appears. The server is
stopped (SIGTERM, then SIGKILL) at the end whatever happens, and must exit
0 without a panic in its log.

Prints, per mode and in all, the number of requests made, of 5xx answers
and of mismatches with the document; exits 1 on any failure, 2 when it
could not run.

    python3 -m pip install -r scripts/api_fuzz-requirements.txt
    TELAR_BIN=target/debug/telar python3 scripts/api_fuzz.py

Reports (schemathesis NDJSON and JUnit, the server logs and a summary of
each failure with its request and answer) go to `--report-dir`, by
default a fresh folder under the system's temporary directory.
"""

from __future__ import annotations

import argparse
import base64
import collections
import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

REPO_ROOT = Path(__file__).resolve().parent.parent
SPEC = REPO_ROOT / "api" / "openapi.yaml"
DEFAULT_BIN = REPO_ROOT / "target" / "debug" / "telar"

# Limits that keep what a generated request can start small and short
# (`telar serve --help`, docs/limits.md). A session is at most 32 x 32
# particles and the server holds at most 4 at once (the janitor deletes
# the fuzzer's within seconds); a study is at most 4 runs on one thread and
# one runs at a time; an equilibrium solve gets 2 s, one at a time.
# Checkpoints every 500 steps give fork and restore something to start from.
SERVER_LIMITS = [
    "--max-sessions", "4",
    "--max-particles", "1024",
    "--max-total-particles", "4096",
    "--max-studies-running", "1",
    "--max-studies-kept", "8",
    "--max-study-runs", "4",
    "--study-threads", "1",
    "--max-equilibrium-solves", "1",
    "--equilibrium-timeout", "2",
    "--checkpoint-every-steps", "500",
]  # fmt: skip

# Every check that compares an answer with the document; the one that
# sends data the document calls invalid and expects a refusal; and the
# ones that send methods a path does not take and expect 405 with `Allow`.
CHECKS = [
    "not_a_server_error",
    "status_code_conformance",
    "content_type_conformance",
    "response_headers_conformance",
    "response_schema_conformance",
    "negative_data_rejection",
    "unsupported_method",
    "allow_header_conformance",
]
# With tokens: a request without a token, or with a wrong one, must be
# refused (401).
AUTH_CHECKS = ["ignored_auth"]
# Checks whose failures are mismatches between an answer and the document.
MISMATCH_CHECKS = {
    "status_code_conformance",
    "content_type_conformance",
    "response_headers_conformance",
    "response_schema_conformance",
}

# Operations not fuzzed, each with its reason.
EXCLUDED_OPERATIONS = {
    # A WebSocket upgrade: with the handshake headers the document asks for,
    # the answer is 101 and the connection becomes a WebSocket, which an
    # HTTP fuzzer cannot read: it waits for the end of a body that the
    # session's frames never let come. The stream has its own checks
    # (api/stream.md, scripts/stream_check.py, tests/server).
    "stream": "WebSocket upgrade (101), not a REST answer",
}

# Fuzzed sessions and studies older than this are deleted (seconds).
JANITOR_AGE = 4.0

def log(msg: str) -> None:
    print(f"api_fuzz: {msg}", flush=True)


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


# --------------------------------------------------------------------------
# A small HTTP client (the standard library only).


def call(
    base: str,
    method: str,
    path: str,
    body: Any = None,
    token: str | None = None,
    timeout: float = 30,
) -> tuple[int, Any]:
    """`method path` with a JSON body; (status, decoded JSON or text)."""
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(base + path, data=data, method=method)
    if data is not None:
        req.add_header("Content-Type", "application/json")
    if token:
        req.add_header("Authorization", f"Bearer {token}")
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            status, raw = r.status, r.read()
    except urllib.error.HTTPError as e:
        status, raw = e.code, e.read()
    try:
        return status, json.loads(raw)
    except ValueError:
        return status, raw.decode("utf-8", "replace")


# --------------------------------------------------------------------------
# The server.


@dataclass
class Server:
    url: str
    process: subprocess.Popen[bytes]
    log_path: Path
    data_dir: Path
    admin: str | None = None
    user: str | None = None


def clean_env() -> dict[str, str]:
    """The environment without any `TELAR_*` setting, so that the server
    runs on its embedded defaults and the flags given here."""
    return {k: v for k, v in os.environ.items() if not k.startswith("TELAR_")}


def make_token(binary: Path, data_dir: Path) -> str:
    """A token of its own (not admin) with quotas, for the fuzzer."""
    out = subprocess.run(
        [
            str(binary),
            "token",
            "create",
            "--data-dir",
            str(data_dir),
            "--name",
            "api-fuzz",
            "--max-sessions",
            "3",
            "--max-particles",
            "3000",
            "--max-studies",
            "1",
        ],
        env=clean_env(),
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    token = out.stdout.strip().splitlines()[-1].strip()
    if not token.startswith("telar_"):
        raise RuntimeError(f"telar token create printed no token: {out.stdout!r} {out.stderr!r}")
    return token


def start_server(binary: Path, base: Path, mode: str) -> Server:
    data_dir = base / "data"
    data_dir.mkdir(parents=True)
    env = clean_env()
    extra: list[str] = []
    admin = user = None
    if mode == "tokens":
        admin = "telar_admin_" + secrets.token_hex(24)
        user = make_token(binary, data_dir)
        env["TELAR_ADMIN_TOKEN"] = admin
        extra = ["--auth", "tokens"]  # and the default --rate-limit (50/s)
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    log_path = base / "server.log"
    cmd = [
        str(binary), "serve", "--addr", f"127.0.0.1:{port}",
        "--data-dir", str(data_dir), *SERVER_LIMITS, *extra,
    ]  # fmt: skip
    with log_path.open("wb") as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=env)
    server = Server(url, proc, log_path, data_dir, admin, user)
    deadline = time.monotonic() + 60
    while True:
        if proc.poll() is not None:
            raise RuntimeError(f"telar serve exited with {proc.returncode}:\n{log_path.read_text(errors='replace')}")
        try:
            if call(url, "GET", "/healthz", timeout=1)[0] == 200:
                return server
        except OSError:
            pass
        if time.monotonic() > deadline:
            stop_server(server)
            raise RuntimeError(
                f"telar serve did not answer /healthz within 60 s:\n{log_path.read_text(errors='replace')}"
            )
        time.sleep(0.05)


def stop_server(server: Server) -> list[str]:
    """SIGTERM, then SIGKILL; the problems seen (empty when it stopped well)."""
    problems = []
    p = server.process
    if p.poll() is not None:
        problems.append(f"the server had already exited with {p.returncode} before the end")
    else:
        p.send_signal(signal.SIGTERM)
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=10)
            problems.append("the server did not stop within 15 s of SIGTERM (killed)")
        if p.returncode != 0 and not problems:
            problems.append(f"the server exited with {p.returncode} after SIGTERM")
    text = server.log_path.read_text(errors="replace")
    for line in text.splitlines():
        if "panicked" in line:
            problems.append(f"panic in the server log: {line.strip()}")
    return problems


# --------------------------------------------------------------------------
# Seeds: a session and a study for the document's example ids (`s1`, `s2`,
# `st1`), so that operations on one id reach the server's logic, not only
# its 404.

SMALL = {
    "version": 1,
    "grid": {"nx": 4, "ny": 4, "spacing": 0.1, "orientation": "vertical"},
    "springs": {"topology": 8, "stiffness": 100},
    "damping": 0.5,
    "pins": {"preset": "top_corners"},
    "integrator": {"method": "beeman", "dt": 1.0e-4},
    "run": {"duration": 0.05, "record_interval": 0.01},
}


def wait_for(what: str, until: float, check) -> None:
    while not check():
        if time.monotonic() > until:
            raise RuntimeError(f"seeding: {what} did not happen in time")
        time.sleep(0.1)


def seed(server: Server) -> set[str]:
    """Make s1 (realtime, slow), s2 (batch, recorded, finished) and st1
    (a one-run study, done); their ids."""
    url, token = server.url, server.user
    until = time.monotonic() + 120
    ids = set()
    made = [
        {"spec": SMALL, "mode": "realtime", "speed": 0.01, "fps": 2},
        {"spec": SMALL, "mode": "batch", "record": True},
    ]
    for body in made:
        status, view = call(url, "POST", "/api/v1/sessions", body, token)
        if status != 201:
            raise RuntimeError(f"seeding: POST /api/v1/sessions answered {status}: {view}")
        ids.add(view["id"])
    batch = view["id"]
    wait_for(
        f"the batch session {batch} finishing",
        until,
        lambda: call(url, "GET", f"/api/v1/sessions/{batch}", token=token)[1].get("status") == "finished",
    )
    study = {"spec": {"version": 1, "name": "fuzz-seed", "base": SMALL}}
    status, view = call(url, "POST", "/api/v1/studies", study, token)
    if status != 201:
        raise RuntimeError(f"seeding: POST /api/v1/studies answered {status}: {view}")
    ids.add(view["id"])
    wait_for(
        "the study st1 ending",
        until,
        lambda: call(url, "GET", f"/api/v1/studies/{view['id']}", token=token)[1].get("status") != "running",
    )
    return ids


class Janitor(threading.Thread):
    """Deletes the fuzzer's sessions and cancels its studies once they are
    JANITOR_AGE s old, so that generated work never piles up."""

    def __init__(self, server: Server, keep: set[str]) -> None:
        super().__init__(daemon=True)
        self.server, self.keep = server, keep
        self.first_seen: dict[str, float] = {}
        self.stopped = threading.Event()
        self.deleted = 0
        self.token = server.admin

    def sweep(self) -> None:
        url, now = self.server.url, time.monotonic()
        _, sessions = call(url, "GET", "/api/v1/sessions", token=self.token, timeout=10)
        _, studies = call(url, "GET", "/api/v1/studies", token=self.token, timeout=10)
        live = [(s["id"], "sessions") for s in sessions.get("sessions", [])]
        live += [(s["id"], "studies") for s in studies.get("studies", []) if s.get("status") == "running"]
        for id_, kind in live:
            if id_ in self.keep:
                continue
            first = self.first_seen.setdefault(id_, now)
            if now - first >= JANITOR_AGE:
                call(url, "DELETE", f"/api/v1/{kind}/{id_}", token=self.token, timeout=20)
                self.deleted += 1

    def run(self) -> None:
        while not self.stopped.wait(1.0):
            try:
                self.sweep()
            except (OSError, ValueError, AttributeError):
                pass  # a busy or rate-limited moment; next time


# --------------------------------------------------------------------------
# schemathesis and its report.


@dataclass
class Outcome:
    mode: str
    requests: int = 0
    statuses: collections.Counter[int] = field(default_factory=collections.Counter)
    failures: dict[str, int] = field(default_factory=dict)  # check -> unique failures
    details: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)  # run, server, report
    exit_code: int | None = None
    seconds: float = 0.0
    seed: str | None = None  # schemathesis's, to repeat the mode with --seed

    @property
    def server_errors(self) -> int:
        return sum(n for s, n in self.statuses.items() if s >= 500)

    @property
    def mismatches(self) -> int:
        return sum(n for c, n in self.failures.items() if c in MISMATCH_CHECKS)

    @property
    def failed(self) -> bool:
        return bool(self.failures or self.problems or self.server_errors or self.exit_code)


def decode(payload: Any, limit: int = 600) -> str:
    """A recorded body as printable text, at most `limit` characters."""
    if isinstance(payload, dict):
        if "$base64" in payload:
            payload = base64.b64decode(payload["$base64"]).decode("utf-8", "replace")
        elif "string" in payload:
            payload = payload["string"]
    text = "" if payload is None else str(payload)
    shown = "".join(c if c.isprintable() else repr(c)[1:-1] for c in text[:limit])
    return shown + ("..." if len(text) > limit else "")


def read_report(path: Path, out: Outcome) -> None:
    seen: set[tuple[str, ...]] = set()
    counts: collections.Counter[str] = collections.Counter()
    for line in path.read_text().splitlines():
        event = json.loads(line)
        name, body = next(iter(event.items()))
        if name == "NonFatalError" or name == "FatalError":
            out.problems.append(f"schemathesis {name}: {json.dumps(body)[:2000]}")
        if name != "ScenarioFinished":
            continue
        recorder = body.get("recorder", {})
        interactions = recorder.get("interactions", {})
        for it in interactions.values():
            out.requests += 1
            status = (it.get("response") or {}).get("status_code")
            if status is not None:
                out.statuses[int(status)] += 1
        for case_id, checks in recorder.get("checks", {}).items():
            for check in checks:
                if check.get("status") != "failure":
                    continue
                failure = check["failure_info"]["failure"]
                it = interactions.get(case_id, {})
                req, resp = it.get("request", {}), it.get("response") or {}
                key = (check["name"], failure["operation"], failure["title"], str(resp.get("status_code")))
                if key in seen:
                    continue
                seen.add(key)
                counts[check["name"]] += 1
                headers = {
                    k: v
                    for k, v in (req.get("headers") or {}).items()
                    if k.lower() in ("content-type", "authorization", "origin", "host")
                }
                out.details.append(
                    "\n".join(
                        [
                            f"[{out.mode}] {check['name']}: {failure['operation']}: {failure['title']}",
                            "  " + failure["message"].strip().replace("\n", "\n  ")[:3000],
                            f"  request: {req.get('method')} {req.get('uri')} {headers}",
                            f"  body: {decode(req.get('body'))}",
                            f"  answer: {resp.get('status_code')} {decode(resp.get('content'))}",
                        ]
                    )
                )
    out.failures = dict(counts)


def schemathesis(server: Server, mode: str, args: argparse.Namespace, report_dir: Path, budget: int) -> Outcome:
    out = Outcome(mode)
    checks = CHECKS + (AUTH_CHECKS if mode == "tokens" else [])
    cmd = [
        sys.executable, "-m", "schemathesis.cli", "run", str(SPEC),
        "--url", server.url,
        "--checks", ",".join(checks),
        "--max-examples", str(args.max_examples),
        "--max-time", str(budget),
        "--workers", str(args.workers),
        "--request-timeout", "30",
        "--report", "ndjson,junit",
        "--report-dir", str(report_dir),
        "--report-ndjson-path", str(report_dir / "events.ndjson"),
        "--report-junit-path", str(report_dir / "junit.xml"),
        "--generation-database", "none",
        "--no-color",
    ]  # fmt: skip
    for op in EXCLUDED_OPERATIONS:
        cmd += ["--exclude-operation-id", op]
    if args.seed is not None:
        cmd += ["--seed", str(args.seed)]
    if mode == "tokens":
        # Stay under the server's default rate limit (50 a second per
        # address and per token, which it checks before the token): a 429
        # in place of the 401 that `ignored_auth` waits for would be a
        # failure of the fuzzer's making. The janitor adds 2 or 3 a second.
        cmd += ["--header", f"Authorization: Bearer {server.user}", "--rate-limit", "40/s"]
    else:
        # The document declares bearerAuth for /api/v1; a server with
        # `--auth none` needs no token, so do not send requests without one
        # as if they were invalid.
        cmd += ["--generation-with-security-parameters", "false"]
    shown = [c.replace(server.user or "\0", "<token>") for c in cmd]
    log(f"[{mode}] {' '.join(shown)}")
    started = time.monotonic()
    env = {
        **os.environ,
        "PYTHONDONTWRITEBYTECODE": "1",  # no __pycache__ in the checkout
    }
    with (report_dir / "schemathesis.txt").open("wb") as text:
        proc = subprocess.Popen(cmd, stdout=text, stderr=subprocess.STDOUT, env=env, start_new_session=True)
        try:
            out.exit_code = proc.wait(timeout=budget + args.grace)
        except subprocess.TimeoutExpired:
            out.problems.append(
                f"schemathesis ran past its budget of {budget} s + {args.grace} s and was killed (a hang?)"
            )
        finally:
            if proc.poll() is None:  # past its time, or this script is being stopped
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
    out.seconds = time.monotonic() - started
    events = report_dir / "events.ndjson"
    if events.is_file():
        read_report(events, out)
    else:
        out.problems.append("schemathesis wrote no report")
    lines = (report_dir / "schemathesis.txt").read_text(errors="replace").splitlines()
    out.seed = next((ln.split(":", 1)[1].strip() for ln in lines if ln.startswith("Seed:")), None)
    tail = lines[-25:]
    if out.exit_code not in (0, 1) or not out.requests:
        out.problems.append("schemathesis did not run properly:\n    " + "\n    ".join(tail))
    return out


def run_mode(binary: Path, mode: str, args: argparse.Namespace, report_root: Path, budget: int) -> Outcome:
    base = Path(tempfile.mkdtemp(prefix=f"telar-fuzz-{mode}-"))
    report_dir = report_root / mode
    report_dir.mkdir(parents=True, exist_ok=True)
    server = janitor = None
    problems: list[str] = []
    try:
        server = start_server(binary, base, mode)
        keep = seed(server)
        log(f"[{mode}] server at {server.url}, seeded {sorted(keep)}")
        janitor = Janitor(server, keep)
        janitor.start()
        out = schemathesis(server, mode, args, report_dir, budget)
    finally:
        if janitor:
            janitor.stopped.set()
            janitor.join(timeout=30)
            log(f"[{mode}] the janitor deleted {janitor.deleted} sessions and studies")
        if server:
            problems = stop_server(server)
            shutil.copy(server.log_path, report_dir / "server.log")
        if args.keep:
            log(f"[{mode}] data directory kept: {base}")
        else:
            shutil.rmtree(base, ignore_errors=True)
    out.problems += problems
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--modes", default="open,tokens", help="comma-separated: open (--auth none), tokens (--auth tokens)")
    p.add_argument(
        "--budget", type=int, default=130, help="seconds of fuzzing in all, split between the modes (default 130)"
    )
    p.add_argument("--max-examples", type=int, default=25, help="cases per operation in each pass (default 25)")
    p.add_argument("--workers", type=int, default=2, help="schemathesis workers (default 2)")
    p.add_argument("--seed", type=int, help="schemathesis seed, to repeat a run")
    p.add_argument(
        "--grace", type=int, default=60, help="seconds past a mode's budget before it counts as hung (default 60)"
    )
    p.add_argument(
        "--report-dir", type=Path, help="where the reports go (default: a fresh folder under the temporary directory)"
    )
    p.add_argument("--keep", action="store_true", help="keep the servers' data directories")
    args = p.parse_args()

    binary = Path(os.environ.get("TELAR_BIN", str(DEFAULT_BIN)))
    if not binary.is_file():
        log(f"no telar binary at {binary}: build it (cargo build) or set TELAR_BIN")
        return 2
    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    if not modes or any(m not in ("open", "tokens") for m in modes):
        log(f"--modes takes open and tokens, got {args.modes!r}")
        return 2
    report_root = args.report_dir or Path(tempfile.mkdtemp(prefix="telar-api-fuzz-"))
    report_root.mkdir(parents=True, exist_ok=True)
    # The open server has more to cover (every route answers); give it more.
    shares = {"open": 0.6, "tokens": 0.4} if len(modes) == 2 else {modes[0]: 1.0}

    # Stopped from outside (a CI timeout): unwind, so that the servers and
    # schemathesis are stopped too.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    started = time.monotonic()
    outcomes = []
    for mode in modes:
        try:
            outcomes.append(run_mode(binary, mode, args, report_root, max(10, int(args.budget * shares[mode]))))
        except (RuntimeError, OSError, subprocess.SubprocessError) as e:
            o = Outcome(mode)
            o.problems.append(f"could not run: {e}")
            outcomes.append(o)

    with (report_root / "failures.txt").open("w") as f:
        for o in outcomes:
            for d in o.details:
                f.write(d + "\n\n")
            for pr in o.problems:
                f.write(f"[{o.mode}] {pr}\n\n")
    total = Outcome("all")
    for o in outcomes:
        total.requests += o.requests
        total.statuses.update(o.statuses)
        for c, n in o.failures.items():
            total.failures[c] = total.failures.get(c, 0) + n
        total.problems += o.problems
    total.seconds = time.monotonic() - started
    print()
    print("requests: made; 5xx: answers with a 5xx status; mismatches: answers whose status, content type,")
    print("headers or body the document does not allow; negative: invalid requests accepted; other: failures")
    print("of the other checks and problems (hangs, panics, the server's exit); mismatches, negative and")
    print("other count distinct (check, operation, status) failures.")
    print(f"{'mode':8} {'requests':>9} {'5xx':>5} {'mismatches':>11} {'negative':>9} {'other':>6} {'seconds':>8}")
    for o in [*outcomes, total]:
        negative = o.failures.get("negative_data_rejection", 0)
        other = sum(o.failures.values()) - o.mismatches - negative + len(o.problems)
        print(
            f"{o.mode:8} {o.requests:9} {o.server_errors:5} {o.mismatches:11} {negative:9} {other:6} {o.seconds:8.0f}"
        )
    print("statuses: " + ", ".join(f"{s}: {n}" for s, n in sorted(total.statuses.items())))
    print("seeds: " + ", ".join(f"{o.mode} {o.seed}" for o in outcomes))
    failed = [o for o in outcomes if o.failed]
    for o in failed:
        for d in o.details[:20]:
            print("\n" + d)
        for pr in o.problems:
            print(f"\n[{o.mode}] {pr}")
    print(f"\nreports: {report_root}")
    if failed:
        log("FAILED: " + ", ".join(o.mode for o in failed))
        return 1
    log("passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
