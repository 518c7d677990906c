"""The server's real stream messages against the contract in ``api/asyncapi.yaml``.

Each test opens real streams of a real ``telar serve`` and checks every
message it receives: a JSON message against the JSON Schema of the AsyncAPI
message whose ``type`` it has (``$ref``s resolved, into ``openapi.yaml`` too,
with the JSON Schema draft 7 that AsyncAPI schemas extend), a binary frame
against the message ``frame``'s ``x-layout``. Messages the tests send are
checked against the client messages' schemas, and refused ones are expected
to be refused by the schema as well. Close codes and reasons are checked
against the channel's ``x-close-codes``, refused upgrades against its
``x-upgrade-errors``.

``TELAR_ASYNCAPI=FILE`` checks against another copy of the document (with
its ``openapi.yaml`` beside it); ``TELAR_ASYNCAPI_TALLY=FILE`` writes how
many messages of each kind were checked (JSON) when the module is done.
"""

from __future__ import annotations

import asyncio
import base64
import json
import os
import re
import secrets
import socket
import struct
import time
from collections import Counter
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
import yaml
from conftest import Server, _start_server, _stop_server
from helpers import small_spec
from jsonschema import Draft7Validator
from referencing import Registry, Resource
from referencing.jsonschema import DRAFT7
from websockets.asyncio.client import ClientConnection, connect
from websockets.exceptions import ConnectionClosed, InvalidStatus

REPO_ROOT = Path(__file__).resolve().parent.parents[2]
ASYNCAPI = Path(os.environ.get("TELAR_ASYNCAPI", str(REPO_ROOT / "api" / "asyncapi.yaml")))
# Its `$ref`s into the REST API's schemas are relative: the file beside it.
OPENAPI = ASYNCAPI.parent / "openapi.yaml"

TALLY: Counter[str] = Counter()


@pytest.fixture(scope="module", autouse=True)
def tally() -> Iterator[Counter[str]]:
    """Counts the messages checked, by kind; written to ``$TELAR_ASYNCAPI_TALLY`` at the end."""
    yield TALLY
    out = os.environ.get("TELAR_ASYNCAPI_TALLY")
    if out:
        Path(out).write_text(json.dumps(dict(sorted(TALLY.items())), indent=2) + "\n")


class Contract:
    """``api/asyncapi.yaml``, ready to check messages with."""

    def __init__(self, path: Path, openapi: Path) -> None:
        self.doc: dict[str, Any] = yaml.safe_load(path.read_text())
        self.uri = path.resolve().as_uri()
        resources = [
            (self.uri, Resource(contents=self.doc, specification=DRAFT7)),
            (openapi.resolve().as_uri(), Resource(contents=yaml.safe_load(openapi.read_text()), specification=DRAFT7)),
        ]
        self.registry: Registry[Any] = Registry().with_resources(resources)
        self.channel: dict[str, Any] = self.doc["channels"]["stream"]
        self.messages: dict[str, dict[str, Any]] = {
            name: self.resolve(ref["$ref"]) for name, ref in self.channel["messages"].items()
        }
        self.layout: dict[str, Any] = self.messages["frame"]["x-layout"]
        # The JSON messages by the `type` their payload schema fixes.
        self.by_type: dict[str, str] = {}
        for name, message in self.messages.items():
            if message.get("contentType", self.doc["defaultContentType"]) != "application/json":
                continue
            payload = self.resolve(message["payload"]["$ref"])
            self.by_type[payload["properties"]["type"]["const"]] = name
        self.sent_by_server = self._operation_messages("send")
        self.sent_by_client = self._operation_messages("receive")
        self._validators: dict[str, Draft7Validator] = {}

    def resolve(self, ref: str) -> dict[str, Any]:
        """A local ``#/...`` reference of the document."""
        assert ref.startswith("#/"), ref
        node: Any = self.doc
        for part in ref[2:].split("/"):
            node = node[part.replace("~1", "/").replace("~0", "~")]
        if isinstance(node, dict) and set(node) == {"$ref"}:
            return self.resolve(node["$ref"])
        assert isinstance(node, dict)
        return node

    def _operation_messages(self, action: str) -> set[str]:
        """The channel's messages that the operations with ``action`` carry (replies included)."""
        names: set[str] = set()
        replies: set[str] = set()
        for op in self.doc["operations"].values():
            if op["action"] != action:
                if "reply" in op:
                    replies |= {m["$ref"].rsplit("/", 1)[1] for m in op["reply"]["messages"]}
                continue
            names |= {m["$ref"].rsplit("/", 1)[1] for m in op["messages"]}
        # A reply goes the other way: the server answers what it receives.
        return names | replies if action == "send" else names

    def validator(self, name: str) -> Draft7Validator:
        """The validator of message ``name``'s payload."""
        if name not in self._validators:
            schema = {"$ref": f"{self.uri}#/components/messages/{name}/payload"}
            self._validators[name] = Draft7Validator(schema, registry=self.registry)
        return self._validators[name]

    def schema_validator(self, name: str) -> Draft7Validator:
        """The validator of ``components.schemas[name]``."""
        return Draft7Validator({"$ref": f"{self.uri}#/components/schemas/{name}"}, registry=self.registry)

    def problems(self, name: str, instance: Any) -> list[str]:
        """What is wrong with ``instance`` as message ``name``'s payload (nothing: empty)."""
        return [
            f"{'/'.join(map(str, e.absolute_path)) or '(message)'}: {e.message}"
            for e in sorted(self.validator(name).iter_errors(instance), key=lambda e: list(map(str, e.path)))
        ]

    def check_json(self, instance: Any) -> str:
        """Check a JSON message from the server against its message's schema; its message name."""
        assert isinstance(instance, dict), f"a text message that is not a JSON object: {instance!r}"
        kind = instance.get("type")
        assert kind in self.by_type, f"a message of type {kind!r}, which asyncapi.yaml does not describe: {instance}"
        name = self.by_type[kind]
        assert name in self.sent_by_server, f"{name} is not a message the server sends, by asyncapi.yaml"
        problems = self.problems(name, instance)
        assert not problems, f"{name} disagrees with asyncapi.yaml:\n  " + "\n  ".join(problems) + f"\n{instance}"
        TALLY[name] += 1
        return name

    def check_frame(self, data: bytes, n: int) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """Check a binary frame against ``x-layout``; its header fields and blocks."""
        lay = self.layout
        assert lay["endianness"] == "little"
        formats = {"u16": "<H", "u32": "<I", "u64": "<Q", "f32": "<f", "f64": "<d"}
        header: dict[str, Any] = {}
        assert len(data) >= lay["header_bytes"], f"a frame of {len(data)} bytes, shorter than its header"
        for f in lay["header"]:
            raw = data[f["offset"] : f["offset"] + f["size"]]
            if f["type"] == "bytes":
                value: Any = raw.decode("ascii")
            else:
                (value,) = struct.unpack(formats[f["type"]], raw)
            if "value" in f:
                assert value == f["value"], f"frame {f['name']} is {value!r}, not {f['value']!r}"
            header[f["name"]] = value
        fields = header["fields"]
        assert fields & lay["reserved_bits_mask"] == 0, f"reserved bits set in fields {fields:#06x}"
        assert header["n"] == n, f"frame n = {header['n']}, the session has {n} particles"
        at = lay["header_bytes"]
        blocks: dict[str, np.ndarray] = {}
        for b in lay["blocks"]:
            if not fields & b["mask"]:
                continue
            assert at % 4 == 0, f"block {b['name']} starts at {at}, not a multiple of 4"
            count = b["components"] * n
            end = at + b["bytes_per_particle"] * n
            assert len(data) >= end, f"the frame ends at byte {len(data)}, before {b['name']} ends at {end}"
            values = np.frombuffer(data, dtype="<f4", count=count, offset=at)
            assert np.isfinite(values).all(), f"{b['name']} holds values that are not finite"
            blocks[b["name"]] = values.reshape(n, b["components"]) if b["components"] > 1 else values
            at = end
        assert len(data) == at, f"a frame of {len(data)} bytes; its header and blocks make {at}"
        TALLY["frame"] += 1
        return header, blocks

    def check_client(self, name: str, instance: Any, valid: bool = True) -> None:
        """Check a message the test sends (``valid``: whether the schema must take it)."""
        assert name in self.sent_by_client, f"{name} is not a message the server receives, by asyncapi.yaml"
        problems = self.problems(name, instance)
        if valid:
            assert not problems, f"the {name} sent disagrees with asyncapi.yaml: {problems}\n{instance}"
        else:
            assert problems, f"asyncapi.yaml takes a {name} that the server refuses: {instance}"
        TALLY[f"sent {name}"] += 1

    def check_close(self, code: int | None, reason: str | None) -> None:
        """Check a close frame from the server against ``x-close-codes``."""
        known = [c for c in self.channel["x-close-codes"] if c["code"] == code]
        assert known, f"close code {code} ({reason!r}) is not in x-close-codes"
        assert any(re.fullmatch(c["reason_pattern"], reason or "") for c in known), (
            f"close {code} with reason {reason!r}, which no reason_pattern of x-close-codes matches"
        )
        assert len((reason or "").encode()) <= 123
        TALLY[f"close {code}"] += 1

    def check_upgrade_error(self, status: int, body: bytes) -> dict[str, Any]:
        """Check an HTTP answer that refused an upgrade against ``x-upgrade-errors``."""
        answer = json.loads(body)
        spec = self.channel["x-upgrade-errors"]
        v = Draft7Validator({"$ref": f"{self.uri}{spec['schema']['$ref']}"}, registry=self.registry)
        problems = [e.message for e in v.iter_errors(answer)]
        assert not problems, f"the refusal {status} disagrees with UpgradeError: {problems}\n{answer}"
        code = answer["error"]["code"]
        assert {"status": status, "code": code} in [
            {"status": e["status"], "code": e["code"]} for e in spec["errors"]
        ], f"{status} {code} is not in x-upgrade-errors"
        TALLY[f"upgrade {status} {code}"] += 1
        return answer


@pytest.fixture(scope="module")
def contract() -> Contract:
    return Contract(ASYNCAPI, OPENAPI)


class Wire:
    """A raw stream connection whose every message is checked against the contract."""

    def __init__(self, ws: ClientConnection, contract: Contract) -> None:
        self.ws = ws
        self.contract = contract
        self.hello: dict[str, Any] = {}
        self.log: list[tuple[str, Any]] = []
        self.pending_frame: dict[str, Any] | None = None
        self.subscription = ["positions", "strain_energy", "observables"]

    @classmethod
    async def open(cls, contract: Contract, url: str, headers: dict[str, str] | None = None) -> Wire:
        ws = await connect(url, additional_headers=headers or {}, max_size=None, open_timeout=10, compression=None)
        wire = cls(ws, contract)
        kind, hello = await wire.recv(10)
        assert kind == "hello", f"the first message is a {kind}"
        return wire

    @property
    def n(self) -> int:
        return int(self.hello["particles"])

    async def recv(self, timeout: float) -> tuple[str, Any]:
        """The next message, checked: ``(message name, JSON object or (header, blocks))``."""
        raw = await asyncio.wait_for(self.ws.recv(), timeout)
        if isinstance(raw, bytes):
            assert self.hello, "a binary frame before the hello"
            header, blocks = self.contract.check_frame(raw, self.n)
            wanted = [b["subscription_field"] for b in self.contract.layout["blocks"] if b["name"] in blocks]
            assert wanted == [f for f in self.subscription if f != "observables"], (
                f"a frame with {wanted} for a subscription of {self.subscription}"
            )
            if "observables" in self.subscription:
                self.pending_frame = {"header": header, "blocks": blocks}
            item: tuple[str, Any] = ("frame", (header, blocks))
        else:
            msg = json.loads(raw)
            name = self.contract.check_json(msg)
            if name == "hello":
                assert not self.hello, "a second hello"
                self.hello = msg
                self._check_hello(msg)
            if name == "subscribed":
                # Frames sent after the answer have the new fields; those before, the old.
                self.subscription = list(msg["fields"])
            if name == "observables":
                assert "observables" in self.subscription, "observables that were not subscribed to"
                if self.pending_frame is not None:
                    h = self.pending_frame["header"]
                    assert (h["step"], h["time"]) == (msg["step"], msg["time"]), "observables of another frame"
                    strain = self.pending_frame["blocks"].get("strain_energy")
                    if strain is not None:
                        assert float(strain.sum()) == pytest.approx(msg["elastic"], rel=1e-4, abs=1e-6)
                    self.pending_frame = None
            item = (name, msg)
        self.log.append(item)
        return item

    def _check_hello(self, hello: dict[str, Any]) -> None:
        n = hello["particles"]
        assert n == hello["grid"]["nx"] * hello["grid"]["ny"]
        for key in ("triangles", "pinned"):
            assert all(p < n for p in hello[key]), f"hello.{key} has an index past {n} particles"
        assert len(hello["triangles"]) % 3 == 0
        assert hello["pinned"] == sorted(hello["pinned"])
        frame = hello["frame"]
        assert frame["header_bytes"] == self.contract.layout["header_bytes"]
        magic = next(f for f in self.contract.layout["header"] if f["name"] == "magic")
        assert frame["magic"] == magic["value"]

    def mark(self) -> int:
        """Where the log is now, for :meth:`expect`."""
        return len(self.log)

    async def until(self, *names: str, timeout: float = 10, where: Callable[[Any], bool] | None = None) -> Any:
        """Read until a message named one of ``names`` (and matching ``where``) comes; that message."""
        return (await self.expect(self.mark(), [(names, where)], timeout=timeout))[0]

    async def expect(
        self, since: int, wants: list[tuple[tuple[str, ...], Callable[[Any], bool] | None]], timeout: float = 10
    ) -> list[Any]:
        """Read until each of ``wants`` (message names, and a test of the message) has come since
        ``since``, in any order; the messages, one for each."""
        found: list[Any] = [None] * len(wants)
        used: set[int] = set()
        deadline = time.monotonic() + timeout
        at = since
        while True:
            while at < len(self.log):
                name, msg = self.log[at]
                for k, (names, where) in enumerate(wants):
                    if found[k] is None and at not in used and name in names and (where is None or where(msg)):
                        found[k] = msg
                        used.add(at)
                at += 1
            if all(f is not None for f in found):
                return found
            left = deadline - time.monotonic()
            if left <= 0:
                missing = [names for (names, _), f in zip(wants, found) if f is None]
                pytest.fail(f"no {missing} within {timeout} s; got {[n for n, _ in self.log[since:]][-30:]}")
            try:
                await self.recv(left)
            except (TimeoutError, asyncio.TimeoutError):
                continue

    async def read_for(self, seconds: float) -> list[tuple[str, Any]]:
        """Everything that comes within ``seconds``."""
        got: list[tuple[str, Any]] = []
        deadline = time.monotonic() + seconds
        while (left := deadline - time.monotonic()) > 0:
            try:
                got.append(await self.recv(left))
            except (TimeoutError, asyncio.TimeoutError):
                break
        return got

    async def read_to_close(self, timeout: float = 15) -> tuple[int | None, str | None]:
        """Read everything until the server closes; the close code and reason, checked."""
        deadline = time.monotonic() + timeout
        try:
            while True:
                left = deadline - time.monotonic()
                if left <= 0:
                    pytest.fail(f"the stream did not close within {timeout} s")
                await self.recv(left)
        except ConnectionClosed:
            pass
        code, reason = self.ws.close_code, self.ws.close_reason
        self.contract.check_close(code, reason)
        return code, reason

    async def send(self, name: str, msg: Any, valid: bool = True) -> None:
        self.contract.check_client(name, msg, valid)
        await self.ws.send(json.dumps(msg))

    async def close(self) -> None:
        await self.ws.close()


def ws_url(server: Server, path: str) -> str:
    return server.url.replace("http://", "ws://") + path


def create(
    server: Server, spec: dict[str, Any] | None = None, headers: dict[str, str] | None = None, **options: Any
) -> dict[str, Any]:
    options.setdefault("fps", 120)
    r = httpx.post(f"{server.url}/api/v1/sessions", json={"spec": spec or small_spec(), **options}, headers=headers)
    assert r.status_code == 201, r.text
    return dict(r.json())


@pytest.fixture
def sessions(server: Server) -> Iterator[Callable[..., dict[str, Any]]]:
    """Create sessions on the shared server, deleted after the test."""
    made: list[str] = []

    def make(spec: dict[str, Any] | None = None, **options: Any) -> dict[str, Any]:
        s = create(server, spec, **options)
        made.append(s["id"])
        return s

    yield make
    for sid in made:
        httpx.delete(f"{server.url}/api/v1/sessions/{sid}")


def test_the_contract_holds_together(contract: Contract) -> None:
    """Every message is carried by an operation, every JSON message has its type, the layout adds up."""
    doc = contract.doc
    assert doc["asyncapi"] == "3.0.0"
    assert contract.sent_by_server | contract.sent_by_client == set(contract.messages)
    assert set(contract.by_type) == set(contract.messages) - {"frame"}
    assert contract.sent_by_client == {"subscribe", "control"}
    # The channel's address is the route the server serves (and the session view's `stream`).
    assert contract.channel["address"] == "/api/v1/sessions/{id}/stream"
    assert set(contract.channel["parameters"]) == {"id"}
    lay = contract.layout
    assert contract.messages["frame"]["contentType"] == "application/octet-stream"
    sizes = {"bytes": None, "u16": 2, "u32": 4, "u64": 8, "f32": 4, "f64": 8}
    at = 0
    for f in lay["header"]:
        assert f["offset"] == at, f"header field {f['name']} at {f['offset']}, expected {at}"
        assert sizes[f["type"]] in (None, f["size"])
        at += f["size"]
    assert at == lay["header_bytes"]
    hello_frame = contract.resolve("#/components/schemas/Hello")["properties"]["frame"]["properties"]
    assert hello_frame["header_bytes"]["const"] == lay["header_bytes"]
    assert {f["name"] for f in lay["header"]} >= {"magic", "version", "fields", "step", "time", "n"}
    masks = 0
    for b in lay["blocks"]:
        assert b["mask"] == 1 << b["bit"]
        assert b["bytes_per_particle"] == b["components"] * sizes[b["type"]]
        masks |= b["mask"]
    assert masks | lay["reserved_bits_mask"] == 0xFFFF and masks & lay["reserved_bits_mask"] == 0
    field_names = contract.resolve("#/components/schemas/FieldName")["enum"]
    assert [b["subscription_field"] for b in lay["blocks"]] + ["observables"] == field_names
    # The document's own examples are messages of their kind.
    for name, message in contract.messages.items():
        for example in message.get("examples", []):
            problems = contract.problems(name, example["payload"])
            assert not problems, f"an example of {name} disagrees with its schema: {problems}"
            TALLY["example"] += 1


def test_hello_frames_and_observables(
    contract: Contract, sessions: Callable[..., dict[str, Any]], server: Server
) -> None:
    session = sessions(fps=120)

    async def run() -> None:
        wire = await Wire.open(contract, ws_url(server, session["stream"]))
        hello = wire.hello
        assert hello["session"] == session["id"] and hello["particles"] == session["particles"]
        for _ in range(20):
            await wire.until("observables")
        await wire.close()
        frames = [m for n, m in wire.log if n == "frame"]
        assert len(frames) >= 20
        steps = [h["step"] for h, _ in frames]
        assert steps == sorted(steps)

    asyncio.run(run())


def test_each_subscription_gets_the_frames_it_asked_for(
    contract: Contract, sessions: Callable[..., dict[str, Any]], server: Server
) -> None:
    session = sessions(fps=120)

    async def run() -> None:
        wire = await Wire.open(contract, ws_url(server, session["stream"]))
        for fields in (["positions"], ["strain_energy"], ["observables"], ["strain_energy", "positions"], []):
            await wire.send("subscribe", {"type": "subscribe", "fields": fields})
            answer = await wire.until("subscribed")
            assert answer["fields"] == wire.subscription
            # Frames in flight may still have the old fields: read on a while.
            await wire.read_for(0.15)
            got = await wire.read_for(0.25)
            kinds = {n for n, _ in got}
            if fields:
                assert kinds & {"frame", "observables"}, f"no frame for {fields}"
            else:
                assert not kinds & {"frame", "observables"}, "frames after fields: []"
        await wire.send(
            "subscribe", {"type": "subscribe", "every": 3, "max_fps": 20, "fields": ["positions", "observables"]}
        )
        answer = await wire.until("subscribed")
        assert (answer["every"], answer["max_fps"]) == (3, 20)
        await wire.read_for(0.5)
        await wire.send("subscribe", {"type": "subscribe", "every": 1})
        answer = await wire.until("subscribed")
        assert answer["max_fps"] == 20 and answer["every"] == 1
        await wire.close()

    asyncio.run(run())


def test_controls_get_acks_and_events(
    contract: Contract, sessions: Callable[..., dict[str, Any]], server: Server
) -> None:
    session = sessions(fps=120)
    nx, ny = session["nx"], session["ny"]
    ops: list[tuple[Any, dict[str, Any]]] = [
        (1, {"op": "pause"}),
        ("two", {"op": "resume"}),
        ({"k": [1, 2]}, {"op": "wind", "velocity": [3.0, 0.0, 0.5], "viscosity": 0.5, "gusts": True}),
        (4, {"op": "wind", "velocity": [0, 0, 0]}),
        (5, {"op": "pin", "i": nx // 2, "j": ny - 1}),
        (None, {"op": "unpin", "i": nx // 2, "j": ny - 1}),
        (7, {"op": "drag", "i": 1, "j": ny - 1, "target": [0.1, -1.0, 0.5]}),
        (8, {"op": "release", "i": 1, "j": ny - 1}),
        (9, {"op": "reset"}),
        (10, {"op": "pause"}),
        (11, {"op": "reset"}),
        (12, {"op": "resume"}),
    ]

    async def run() -> None:
        wire = await Wire.open(contract, ws_url(server, session["stream"]))
        await wire.until("observables")
        for msg_id, op in ops:
            msg: dict[str, Any] = {"type": "control", "control": op}
            if msg_id is not None:
                msg["id"] = msg_id
            since = wire.mark()
            await wire.send("control", msg)
            name = op["op"]
            wants: list[tuple[tuple[str, ...], Callable[[Any], bool] | None]] = [
                (("ack",), lambda m, name=name: m["op"] == name),
                (("applied",), lambda m, name=name: m["op"] == name),
            ]
            if name in ("pin", "unpin", "reset"):
                wants.append((("pinned",), None))
            if name in ("pause", "resume"):
                status = "paused" if name == "pause" else "running"
                wants.append((("status",), lambda m, status=status: m["status"] == status))
            ack = (await wire.expect(since, wants))[0]
            assert ack.get("id") == msg_id
        # `null` counts as no id.
        await wire.send("control", {"type": "control", "id": None, "control": {"op": "pause"}})
        ack = await wire.until("ack")
        assert "id" not in ack
        await wire.read_for(0.2)
        await wire.close()

    asyncio.run(run())


# A message the server refuses, whether asyncapi.yaml's client schema takes it
# (an off-grid index is well-formed but out of range), and the error expected.
REFUSED: list[tuple[str, str | dict[str, Any], bool, str, str | None]] = [
    ("subscribe", "not json", False, "malformed_json", "body"),
    ("subscribe", "[1, 2]", False, "invalid_body", "body"),
    ("subscribe", {"type": "bogus"}, False, "invalid_body", "type"),
    ("subscribe", {"type": 3}, False, "invalid_body", "type"),
    ("subscribe", {"every": 2}, False, "invalid_body", "type"),
    ("subscribe", {"type": "subscribe", "every": 0}, False, "invalid_value", "every"),
    ("subscribe", {"type": "subscribe", "every": 1.5}, False, "invalid_body", "every"),
    ("subscribe", {"type": "subscribe", "max_fps": 0}, False, "invalid_value", "max_fps"),
    ("subscribe", {"type": "subscribe", "max_fps": None}, False, "invalid_body", "max_fps"),
    ("subscribe", {"type": "subscribe", "fields": ["nope"]}, False, "invalid_body", "fields[0]"),
    ("subscribe", {"type": "subscribe", "rate": 5}, False, "invalid_body", None),
    ("control", {"type": "control", "id": 1, "control": {"op": "frobnicate"}}, False, "invalid_body", "control.op"),
    ("control", {"type": "control", "id": 2, "control": {"op": "pin", "i": 1}}, False, "invalid_body", "control.j"),
    ("control", {"type": "control", "id": 3, "control": {"op": "pin", "i": -1, "j": 0}}, False, "invalid_body", None),
    (
        "control",
        {"type": "control", "id": 4, "control": {"op": "pin", "i": 1, "j": 0, "k": 2}},
        False,
        "invalid_body",
        None,
    ),
    (
        "control",
        {"type": "control", "id": 5, "control": {"op": "wind", "viscosity": -1}},
        False,
        "invalid_value",
        "viscosity",
    ),
    (
        "control",
        {"type": "control", "id": 6, "control": {"op": "wind", "velocity": [1e10, 0, 0]}},
        False,
        "invalid_value",
        None,
    ),
    (
        "control",
        {"type": "control", "id": 7, "control": {"op": "drag", "i": 1, "j": 1, "target": [2e6, 0, 0]}},
        False,
        "invalid_value",
        "target[0]",
    ),
    ("control", {"type": "control", "id": [{"a": 1}], "control": {"op": "pause"}}, False, "invalid_body", "id"),
    ("control", {"type": "control", "control": {"op": "pause"}, "extra": 1}, False, "invalid_body", None),
    ("control", {"type": "control", "id": 8, "control": {"op": "pin", "i": 99, "j": 0}}, True, "invalid_value", "i"),
    (
        "control",
        {"type": "control", "id": 9, "control": {"op": "release", "i": 0, "j": 99}},
        True,
        "invalid_value",
        "j",
    ),
]


def test_refused_messages_get_errors(
    contract: Contract, sessions: Callable[..., dict[str, Any]], server: Server
) -> None:
    session = sessions(fps=60)

    async def run() -> None:
        wire = await Wire.open(contract, ws_url(server, session["stream"]))
        for name, msg, schema_valid, code, field in REFUSED:
            if isinstance(msg, str):
                contract.check_client(name, msg, valid=False)
                await wire.ws.send(msg)
            else:
                await wire.send(name, msg, valid=schema_valid)
            error = await wire.until("error", "subscribed", "ack")
            assert error["type"] == "error", f"{msg} was taken: {error}"
            assert error["code"] == code, (msg, error)
            if field is not None:
                assert error.get("field") == field, (msg, error)
            sent_id = msg.get("id") if isinstance(msg, dict) and code in ("invalid_value",) else None
            assert error.get("id") == sent_id, (msg, error)
        await wire.ws.send(b"\x00\x01")
        error = await wire.until("error")
        assert error["code"] == "binary_not_accepted"
        # The connection is still open and the subscription as it was.
        await wire.until("observables")
        await wire.close()

    asyncio.run(run())


def test_unknown_fields_of_an_operation_without_fields_are_refused(
    contract: Contract, sessions: Callable[..., dict[str, Any]], server: Server
) -> None:
    session = sessions(fps=60)

    async def run() -> dict[str, Any]:
        wire = await Wire.open(contract, ws_url(server, session["stream"]))
        await wire.send("control", {"type": "control", "id": 1, "control": {"op": "pause", "extra": 1}}, valid=False)
        answer = await wire.until("error", "ack")
        await wire.close()
        return dict(answer)

    answer = asyncio.run(run())
    assert answer["type"] == "error" and answer["code"] == "invalid_body", answer


def test_a_finishing_session_sends_its_status_and_closes(
    contract: Contract, sessions: Callable[..., dict[str, Any]], server: Server
) -> None:
    spec = small_spec(run={"duration": 2, "record_interval": 0.01})
    session = sessions(spec, mode="batch")

    async def run() -> None:
        wire = await Wire.open(contract, ws_url(server, session["stream"]))
        await wire.send("subscribe", {"type": "subscribe", "max_fps": 60})
        code, reason = await wire.read_to_close()
        assert code == 1000
        statuses = [m for n, m in wire.log if n == "status"]
        # The final status exactly once, last.
        assert [m["status"] for m in statuses] == ["finished"], statuses
        assert wire.log[-1][0] == "status"
        # One that connects afterwards: hello, the last frame, the status, the close.
        late = await Wire.open(contract, ws_url(server, session["stream"]))
        assert late.hello["status"] == "finished"
        await late.read_to_close()
        assert [n for n, _ in late.log] == ["hello", "frame", "observables", "status"]
        assert late.log[-1][1]["status"] == "finished"

    asyncio.run(run())


def test_a_diverging_session_says_why(
    contract: Contract, sessions: Callable[..., dict[str, Any]], server: Server
) -> None:
    spec = small_spec(springs={"topology": 8, "stiffness": 50})
    spec["run"] = {"duration": 5, "record_interval": 0.01, "divergence_stretch": 1.05}
    session = sessions(spec, mode="realtime", speed=0.5)

    async def run() -> None:
        wire = await Wire.open(contract, ws_url(server, session["stream"]))
        await wire.read_to_close()
        final = [m for n, m in wire.log if n == "status"]
        assert [m["status"] for m in final] == ["diverged"], final
        assert all(isinstance(m.get("reason"), str) and "diverged at step" in m["reason"] for m in final)

    asyncio.run(run())


def test_tearing_and_mending_send_the_topology(
    contract: Contract, sessions: Callable[..., dict[str, Any]], server: Server
) -> None:
    n = 8
    spec = small_spec(
        n,
        n,
        springs={"topology": 8, "stiffness": 1000},
        gravity=[0, 0, 0],
        damping=1,
        pins={"preset": "left_edge"},
        integrator={"method": "beeman", "dt": 1e-3},
        tearing={"strain": 0.3},
    )
    session = sessions(spec, fps=60, speed=4)

    async def run() -> None:
        wire = await Wire.open(contract, ws_url(server, session["stream"]))
        whole = len(wire.hello["triangles"])
        assert whole == 6 * (n - 1) ** 2
        for j in range(n):
            target = [0.1 * (n - 1) + 1.0, -0.1 * j, 0.0]
            await wire.send(
                "control", {"type": "control", "id": j, "control": {"op": "drag", "i": n - 1, "j": j, "target": target}}
            )
        torn = await wire.until("topology", timeout=30)
        assert len(torn["triangles"]) < whole and torn["broken_springs"] > 0
        since = wire.mark()
        await wire.send("control", {"type": "control", "id": "mend", "control": {"op": "reset"}})
        mended, _ = await wire.expect(
            since, [(("topology",), lambda m: m["broken_springs"] == 0), (("ack",), lambda m: m.get("id") == "mend")]
        )
        assert len(mended["triangles"]) == whole
        await wire.close()

    asyncio.run(run())


async def refused(url: str, headers: dict[str, str] | None = None) -> tuple[int, bytes]:
    """The HTTP status and body of an upgrade the server refuses."""
    with pytest.raises(InvalidStatus) as e:
        await connect(url, additional_headers=headers or {}, open_timeout=10)
    return e.value.response.status_code, bytes(e.value.response.body or b"")


def test_refused_upgrades(contract: Contract, sessions: Callable[..., dict[str, Any]], server: Server) -> None:
    session = sessions(fps=60)

    async def run() -> None:
        status, body = await refused(ws_url(server, "/api/v1/sessions/s999999/stream"))
        assert status == 404 and contract.check_upgrade_error(status, body)["error"]["field"] == "id"
        status, body = await refused(ws_url(server, session["stream"]), {"Origin": "http://elsewhere.example"})
        assert status == 403
        contract.check_upgrade_error(status, body)

    asyncio.run(run())
    r = httpx.get(server.url + session["stream"])
    assert r.status_code == 400
    contract.check_upgrade_error(r.status_code, r.content)


def test_tickets_and_tokens(contract: Contract, auth_server: Server, admin_token: str) -> None:
    auth = {"Authorization": f"Bearer {admin_token}"}
    session = create(auth_server, headers=auth)
    query = contract.channel["bindings"]["ws"]["query"]
    headers = contract.channel["bindings"]["ws"]["headers"]

    order = [(e["status"], e["code"]) for e in contract.channel["x-upgrade-errors"]["errors"]]

    async def run() -> None:
        # The first check that applies answers, in x-upgrade-errors' order: the origin before the
        # token, the token before the session.
        seen = []
        for path, extra in [
            (session["stream"], {"Origin": "http://elsewhere.example"}),
            ("/api/v1/sessions/s999999/stream", {}),
            ("/api/v1/sessions/s999999/stream", auth),
        ]:
            status, body = await refused(ws_url(auth_server, path), extra)
            seen.append((status, contract.check_upgrade_error(status, body)["error"]["code"]))
        assert seen == [(403, "forbidden_origin"), (401, "unauthorized"), (404, "not_found")]
        assert order.index(seen[0]) < order.index(seen[1]) < order.index(seen[2])
        assert not list(Draft7Validator(headers).iter_errors(auth))
        wire = await Wire.open(contract, ws_url(auth_server, session["stream"]), auth)
        await wire.until("observables")
        await wire.close()
        r = httpx.post(f"{auth_server.url}/api/v1/sessions/{session['id']}/ticket", headers=auth)
        assert r.status_code == 201, r.text
        ticket = r.json()
        assert not list(Draft7Validator(query).iter_errors({"ticket": ticket["ticket"]}))
        assert ticket["stream"].startswith(session["stream"] + "?ticket=")
        wire = await Wire.open(contract, ws_url(auth_server, ticket["stream"]))
        await wire.until("observables")
        await wire.close()
        # Used once, it is gone.
        with pytest.raises(InvalidStatus) as e:
            await connect(ws_url(auth_server, ticket["stream"]), open_timeout=10)
        contract.check_upgrade_error(e.value.response.status_code, bytes(e.value.response.body or b""))

    try:
        asyncio.run(run())
    finally:
        httpx.delete(f"{auth_server.url}/api/v1/sessions/{session['id']}", headers=auth)


class RawSocket:
    """A WebSocket client by hand, to break the framing rules and to leave pings unanswered."""

    def __init__(self, server: Server, path: str) -> None:
        host, port = server.url.removeprefix("http://").split(":")
        self.sock = socket.create_connection((host, int(port)), timeout=10)
        key = base64.b64encode(secrets.token_bytes(16)).decode()
        self.sock.sendall(
            (
                f"GET {path} HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
            ).encode()
        )
        self.buf = b""
        while b"\r\n\r\n" not in self.buf:
            self.buf += self._more()
        head, self.buf = self.buf.split(b"\r\n\r\n", 1)
        assert head.startswith(b"HTTP/1.1 101"), head

    def _more(self) -> bytes:
        data = self.sock.recv(65536)
        if not data:
            raise ConnectionError("the server closed the connection")
        return data

    def _take(self, n: int) -> bytes:
        while len(self.buf) < n:
            self.buf += self._more()
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def send_frame(self, opcode: int, payload: bytes, *, masked: bool = True, rsv: int = 0) -> None:
        first = 0x80 | rsv << 4 | opcode
        mask_bit = 0x80 if masked else 0
        assert len(payload) < 126
        frame = bytes([first, mask_bit | len(payload)])
        if masked:
            mask = secrets.token_bytes(4)
            frame += mask + bytes(b ^ mask[k % 4] for k, b in enumerate(payload))
        else:
            frame += payload
        self.sock.sendall(frame)

    def read_frame(self) -> tuple[int, bytes]:
        first, second = self._take(2)
        length = second & 0x7F
        if length == 126:
            (length,) = struct.unpack(">H", self._take(2))
        elif length == 127:
            (length,) = struct.unpack(">Q", self._take(8))
        return first & 0x0F, self._take(length)

    def read_to_close(self, contract: Contract, timeout: float = 15) -> tuple[int, str]:
        """Read frames (checking the JSON ones; pings left unanswered) until the close."""
        deadline = time.monotonic() + timeout
        hello: dict[str, Any] = {}
        while time.monotonic() < deadline:
            opcode, payload = self.read_frame()
            if opcode == 0x8:
                code, reason = struct.unpack(">H", payload[:2])[0], payload[2:].decode()
                contract.check_close(code, reason)
                return code, reason
            if opcode == 0x1:
                msg = json.loads(payload)
                contract.check_json(msg)
                hello = hello or msg
            elif opcode == 0x2:
                contract.check_frame(payload, hello["particles"])
        pytest.fail(f"no close within {timeout} s")

    def close(self) -> None:
        self.sock.close()


@pytest.fixture
def strict_server(telar_bin: Path, tmp_path: Path) -> Iterator[Server]:
    """A server of its own, quick to ping and strict about clients, to be shut down by its test."""
    srv = _start_server(
        telar_bin,
        tmp_path,
        ["--ws-ping-interval", "1", "--ws-send-timeout", "1", "--max-clients", "2", "--max-ws-message-bytes", "1024"],
    )
    yield srv
    _stop_server(srv)


def test_close_codes(contract: Contract, strict_server: Server) -> None:
    srv = strict_server
    session = create(srv, fps=30)
    path = session["stream"]

    # 1002: an unmasked frame, a reserved bit, a close code that may not be sent; 1007: a text message
    # that is not UTF-8.
    for kwargs, payload, opcode, want, why in [
        ({"masked": False}, b'{"type":"subscribe"}', 0x1, 1002, "protocol error: "),
        ({"rsv": 0b100}, b'{"type":"subscribe"}', 0x1, 1002, "protocol error: "),
        ({}, struct.pack(">H", 1005), 0x8, 1002, "Protocol violation"),
        ({}, b"\xff\xfe", 0x1, 1007, "text message is not valid UTF-8"),
    ]:
        raw = RawSocket(srv, path)
        raw.send_frame(opcode, payload, **kwargs)
        code, reason = raw.read_to_close(contract)
        assert code == want and reason.startswith(why), (code, reason)
        raw.close()
    # 1008: pings left unanswered.
    raw = RawSocket(srv, path)
    code, reason = raw.read_to_close(contract)
    assert code == 1008 and "pong" in reason
    raw.close()

    async def run() -> None:
        # 1009: a message over --max-ws-message-bytes.
        wire = await Wire.open(contract, ws_url(srv, path))
        await wire.ws.send(json.dumps({"type": "subscribe", "pad": "x" * 2000}))
        code, _ = await wire.read_to_close()
        assert code == 1009
        # 429: over --max-clients (once the place of the one just closed is free).
        url = f"{srv.url}/api/v1/sessions/{session['id']}"
        deadline = time.monotonic() + 5
        while httpx.get(url).json()["clients"] > 0 and time.monotonic() < deadline:
            await asyncio.sleep(0.02)
        a = await Wire.open(contract, ws_url(srv, path))
        b = await Wire.open(contract, ws_url(srv, path))
        for quiet in (a, b):  # no frames, so that nothing piles up unread while pings go on
            await quiet.send("subscribe", {"type": "subscribe", "fields": []})
            await quiet.until("subscribed")
        with pytest.raises(InvalidStatus) as e:
            await connect(ws_url(srv, path), open_timeout=10)
        contract.check_upgrade_error(e.value.response.status_code, bytes(e.value.response.body or b""))
        await b.close()
        # 1000: the session deleted; 1001: the server shutting down.
        other = create(srv, fps=30)
        c = await Wire.open(contract, ws_url(srv, other["stream"]))
        assert httpx.delete(f"{srv.url}/api/v1/sessions/{other['id']}").status_code == 200
        code, _ = await c.read_to_close()
        assert code == 1000
        assert [m["status"] for n, m in c.log if n == "status"][-1] == "stopped"
        srv.process.terminate()
        code, _ = await a.read_to_close()
        assert code == 1001

    asyncio.run(run())
