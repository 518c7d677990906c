"""The error exceptions, against what the server really answers."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest
from helpers import small_spec

from telar_client import (
    ApiError,
    BadRequestError,
    Client,
    ConflictError,
    NotFoundError,
    Session,
    TelarConnectionError,
    TelarError,
    UnauthorizedError,
    ValidationError,
)


def spec_with(**grid: Any) -> dict[str, Any]:
    spec = small_spec()
    spec["grid"] = {**spec["grid"], **grid}
    return spec


@pytest.mark.parametrize(
    ("body", "code", "field"),
    [
        ({"spec": spec_with(nx=0)}, "invalid_spec", "spec.grid.nx"),
        ({"spec": spec_with(nz=3)}, "invalid_body", "spec.grid.nz"),
        ({"spec": small_spec(), "speed": 1000}, "invalid_value", "speed"),
        ({"spec": small_spec(), "threads": 0}, "invalid_value", "threads"),
        (
            {"spec": {**small_spec(), "integrator": {"method": "beeman", "dt": 0.005}}},
            "invalid_spec",
            "spec.integrator.dt",
        ),
    ],
)
def test_bad_session_bodies(client: Client, body: dict[str, Any], code: str, field: str) -> None:
    spec = body.pop("spec")
    with pytest.raises(ValidationError) as err:
        client.create_session(spec, **body)
    e = err.value
    assert (e.status, e.code, e.field) == (422, code, field)
    assert e.message and field.split(".")[-1] in e.message
    assert isinstance(e, ApiError) and isinstance(e, TelarError)


def test_unknown_session(client: Client) -> None:
    with pytest.raises(NotFoundError) as err:
        client.session("s999999")
    assert (err.value.status, err.value.code, err.value.field) == (404, "not_found", "id")
    assert "s999999" in err.value.message


def test_control_of_an_ended_session(make_session: Callable[..., Session]) -> None:
    session = make_session(mode="batch")
    session.wait(timeout=10)
    with pytest.raises(ConflictError) as err:
        session.pause()
    assert (err.value.status, err.value.code, err.value.field) == (409, "session_ended", None)


def test_bad_control_values(make_session: Callable[..., Session]) -> None:
    session = make_session()
    with pytest.raises(ValidationError) as err:
        session.pin(8, 0)
    assert (err.value.code, err.value.field) == ("invalid_value", "i")
    with pytest.raises(ValidationError) as err:
        session.drag(0, 99, [0, 0, 0])
    assert (err.value.code, err.value.field) == ("invalid_value", "j")
    with pytest.raises(ValidationError) as err:
        session.drag(1, 1, [0, 0, 2e6])
    assert (err.value.code, err.value.field) == ("invalid_value", "target[2]")
    with pytest.raises(ValidationError) as err:
        session.set_wind(velocity=[1.0, 2.0])
    assert (err.value.code, err.value.field) == ("invalid_body", "velocity")
    with pytest.raises(ValidationError) as err:
        session.set_wind(viscosity=1e8)  # too viscous for the explicit step
    assert (err.value.code, err.value.field) == ("invalid_value", "viscosity")
    with pytest.raises(BadRequestError) as bad:
        session.unpin(-1, 0)
    assert (bad.value.status, bad.value.code, bad.value.field) == (400, "bad_path", "i")


def test_bad_fork_step(make_session: Callable[..., Session]) -> None:
    session = make_session(mode="batch")
    session.wait(timeout=10)
    with pytest.raises(ValidationError) as err:
        session.fork(at_step=7)
    assert (err.value.code, err.value.field) == ("invalid_value", "at_step")


def test_bad_file_name(make_session: Callable[..., Session]) -> None:
    session = make_session(mode="batch")
    with pytest.raises(NotFoundError) as err:
        session.file("run.log")
    assert (err.value.code, err.value.field) == ("not_found", "name")


def test_bad_studies(client: Client) -> None:
    with pytest.raises(ValidationError) as err:
        client.start_study("no-such-study")
    assert (err.value.status, err.value.code, err.value.field) == (422, "invalid_value", "builtin")
    with pytest.raises(NotFoundError) as nf:
        client.study("st999999")
    assert (nf.value.code, nf.value.field) == ("not_found", "id")


def test_bad_run_queries(client: Client) -> None:
    with pytest.raises(ValidationError) as err:
        client.runs(kind="job")
    assert (err.value.code, err.value.field) == ("invalid_value", "kind")
    with pytest.raises(NotFoundError) as nf:
        client.run("zz")
    assert (nf.value.code, nf.value.field) == ("not_found", "id")


def test_method_not_allowed_and_unknown_route(client: Client) -> None:
    with pytest.raises(ApiError) as err:
        client.request("PUT", "/api/v1/sessions")
    assert (err.value.status, err.value.code) == (405, "method_not_allowed")
    with pytest.raises(NotFoundError) as nf:
        client.request("GET", "/api/v1/session")
    assert nf.value.code == "not_found" and nf.value.field is None


def test_tokens(auth_server: Any, admin_token: str) -> None:
    with Client(auth_server.url) as anonymous:
        assert anonymous.health() == {"status": "ok"}  # never needs a token
        with pytest.raises(UnauthorizedError) as err:
            anonymous.sessions()
        assert (err.value.status, err.value.code) == (401, "unauthorized")
        assert err.value.headers.get("www-authenticate", "").startswith("Bearer")
    with Client(auth_server.url, token="telar_t1_" + "0" * 40) as wrong:
        with pytest.raises(UnauthorizedError):
            wrong.sessions()
    with Client(auth_server.url, token=admin_token) as admin:
        session = admin.create_session(small_spec(), fps=120)
        try:
            frame = next(session.iter_frames(timeout=5))  # the token opens the stream too
            assert frame.positions is not None and frame.positions.shape == (64, 3)
            with Client(auth_server.url) as anonymous:
                with pytest.raises(UnauthorizedError):
                    next(Session(anonymous, session.view).iter_frames(timeout=5))
        finally:
            session.delete()


def test_unreachable_server() -> None:
    with Client("http://127.0.0.1:1", timeout=2) as nobody:
        with pytest.raises(TelarConnectionError):
            nobody.health()
