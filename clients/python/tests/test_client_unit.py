"""The HTTP side of the client against a scripted transport (no server)."""

from __future__ import annotations

import json
from pathlib import Path

import httpx
import pytest

from telar_client import (
    ApiError,
    Client,
    ConflictError,
    RateLimitError,
    ServerError,
    ValidationError,
)
from telar_client.errors import error_from_status


def test_error_body_is_parsed() -> None:
    body = {
        "error": {
            "code": "invalid_spec",
            "message": "spec.grid.nx: must be between 1 and 2048, got 0",
            "field": "spec.grid.nx",
        }
    }
    e = error_from_status(422, json.dumps(body).encode(), method="POST", url="http://x/api/v1/sessions")
    assert isinstance(e, ValidationError)
    assert (e.status, e.code, e.field) == (422, "invalid_spec", "spec.grid.nx")
    assert e.message.startswith("spec.grid.nx: must be")
    assert "422 invalid_spec [spec.grid.nx]" in str(e)


def test_error_bodies_that_are_not_the_shape() -> None:
    plain = error_from_status(502, b"Bad Gateway")
    assert isinstance(plain, ServerError) and plain.code is None and plain.message == "Bad Gateway"
    empty = error_from_status(409, b"")
    assert isinstance(empty, ConflictError) and empty.message == "HTTP 409" and empty.field is None
    odd = error_from_status(418, b'{"error": "teapot"}')
    assert type(odd) is ApiError and odd.code is None
    limited = error_from_status(
        429, b'{"error": {"code": "rate_limited", "message": "slow down"}}', headers={"Retry-After": "2"}
    )
    assert isinstance(limited, RateLimitError) and limited.retry_after == 2.0


def test_token_and_elsewhere_redirect_are_followed(tmp_path: Path) -> None:
    seen: list[httpx.Request] = []

    def answer(request: httpx.Request) -> httpx.Response:
        seen.append(request)
        if request.url.host == "a.example":
            return httpx.Response(
                307,
                headers={"Location": "http://b.example:9/api/v1/sessions/b.s1/pause"},
                json={"error": {"code": "elsewhere", "message": "on replica b"}},
            )
        return httpx.Response(200, json={"op": "pause", "step": 12, "status": "paused"})

    with Client("http://a.example:8", token="telar_t1_secret", transport=httpx.MockTransport(answer)) as client:
        ack = client.request_json("POST", "/api/v1/sessions/b.s1/pause")
    assert ack == {"op": "pause", "step": 12, "status": "paused"}
    assert [str(r.url) for r in seen] == [
        "http://a.example:8/api/v1/sessions/b.s1/pause",
        "http://b.example:9/api/v1/sessions/b.s1/pause",
    ]
    assert all(r.headers["authorization"] == "Bearer telar_t1_secret" for r in seen)
    assert all(r.method == "POST" for r in seen)


def test_ws_urls() -> None:
    with Client("https://telar.example/base/") as client:
        assert client.ws_url("/api/v1/sessions/s1/stream") == "wss://telar.example/base/api/v1/sessions/s1/stream"
        assert client.stream_headers == {}
    with Client("http://127.0.0.1:8080", token="t") as client:
        assert client.ws_url("/x") == "ws://127.0.0.1:8080/x"
        assert client.stream_headers == {"Authorization": "Bearer t"}


def test_download_goes_into_a_folder(tmp_path: Path) -> None:
    def answer(request: httpx.Request) -> httpx.Response:
        return httpx.Response(200, content=b"step,time\n0,0\n")

    with Client("http://h", transport=httpx.MockTransport(answer)) as client:
        into_folder = client.download("/api/v1/sessions/s1/files/series.csv", tmp_path)
        as_file = client.download("/api/v1/sessions/s1/files/series.csv", tmp_path / "other.csv")
    assert into_folder == tmp_path / "series.csv" and into_folder.read_bytes() == b"step,time\n0,0\n"
    assert as_file == tmp_path / "other.csv" and as_file.read_bytes() == b"step,time\n0,0\n"


def test_a_failed_download_raises_and_writes_nothing(tmp_path: Path) -> None:
    def answer(request: httpx.Request) -> httpx.Response:
        return httpx.Response(404, json={"error": {"code": "not_found", "message": "no file", "field": "name"}})

    with Client("http://h", transport=httpx.MockTransport(answer)) as client:
        with pytest.raises(ApiError) as err:
            client.download("/api/v1/sessions/s1/files/nope", tmp_path)
    assert (err.value.status, err.value.field) == (404, "name")
    assert list(tmp_path.iterdir()) == []
