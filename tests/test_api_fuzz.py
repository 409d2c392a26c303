"""Fuzz the API: whatever arrives, the answer is never a 5xx, and every refusal has a reason."""

from __future__ import annotations

import json
from urllib.parse import urlencode

import pytest
from fastapi.testclient import TestClient
from hypothesis import given
from hypothesis import strategies as st

from app.kinematics import PRESETS, REASONS, parameter_choices, parameter_names, parameter_range
from app.rooms import Room
from app.web import create_app
from app.web.errors import SERVICE_REASONS
from app.web.html import REASON_HEADER

NAMES = parameter_names()
KNOWN_REASONS = set(REASONS) | set(SERVICE_REASONS)

json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner,
                                                                max_size=4),
    max_leaves=12)


def field_value(name: str) -> st.SearchStrategy:
    """In range, at and beyond the bounds, wrong types, non-finite numbers."""
    choices = parameter_choices(name)
    if choices is not None:
        return st.sampled_from(choices) | json_values
    rng = parameter_range(name)
    span = rng.max - rng.min
    return (st.floats(rng.min, rng.max) | st.floats(rng.min - span, rng.max + span)
            | st.sampled_from([rng.min, rng.max, float("nan"), float("inf"), -1e308])
            | json_values)


design_bodies = st.fixed_dictionaries({}, optional={n: field_value(n) for n in NAMES}) | \
    st.dictionaries(st.sampled_from([*NAMES, "preset", "samples", "arrays", "x"]), json_values,
                    max_size=5)


@pytest.fixture(scope="module")
def client():
    shared = Room(PRESETS["paper-prototype"], samples=32)
    with TestClient(create_app(shared), base_url="http://127.0.0.1",
                    raise_server_exceptions=False) as c:
        c.shared = shared
        yield c


def check(response) -> None:
    assert response.status_code < 500, response.text
    if response.status_code >= 400 and "text/html" in response.headers.get("content-type", ""):
        assert response.headers[REASON_HEADER] in KNOWN_REASONS, response.text   # a page
    elif response.status_code >= 400:
        body = response.json()
        assert body["reason"] in KNOWN_REASONS, body
        assert isinstance(body["message"], str) and len(body["message"]) > 10, body


def send(client, method: str, path: str, body) -> object:
    content = json.dumps(body).encode()    # NaN / Infinity tokens included on purpose
    return client.request(method, path, content=content,
                          headers={"content-type": "application/json"})


@given(body=design_bodies)
def test_put_design_never_fails_and_a_success_is_what_was_asked(client, body):
    response = send(client, "PUT", "/api/design", body)
    check(response)
    if response.status_code == 200:
        design = response.json()["design"]
        assert client.shared.design.as_dict() == design
        assert all(design[k] == v for k, v in body.items() if k in NAMES)


@given(body=design_bodies, samples=st.integers(-5, 30) | json_values)
def test_solve_never_fails(client, body, samples):
    check(send(client, "POST", "/api/solve", {**body, "samples": samples, "arrays": False}))


@given(body=json_values)
def test_any_json_body(client, body):
    check(send(client, "PUT", "/api/design", body))
    check(send(client, "POST", "/api/solve", body))


@given(raw=st.binary(max_size=200))
def test_any_bytes_body(client, raw):
    check(client.put("/api/design", content=raw, headers={"content-type": "application/json"}))


query_items = st.lists(st.tuples(st.sampled_from([*NAMES, "preset", "samples", "crank_deg", "q"])
                                 | st.text(max_size=6),
                                 st.text(max_size=12) | st.floats().map(repr)), max_size=4)


@given(items=query_items)
def test_any_share_link_or_export_query(client, items):
    query = urlencode(items)
    check(client.get(f"/share?{query}", follow_redirects=False))
    check(client.get(f"/api/export/cycle.csv?{query}"))


@given(path=st.text(st.characters(min_codepoint=33, max_codepoint=0x2FFF,
                                  blacklist_characters="\x7f"), max_size=30))
def test_any_path(client, path):
    check(client.get("/" + path.lstrip("/"), follow_redirects=False))
