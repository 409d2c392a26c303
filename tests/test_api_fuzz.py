"""Fuzz the API: whatever arrives, the answer is never a 5xx, and every refusal has a reason."""

from __future__ import annotations

import json
from urllib.parse import quote, urlencode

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


# ---------------------------------------------------------------- every operation of the schema

FLOAT_MAX = 1.7976931348623157e308
EXTREMES = [0, -1, 1, 1e308, -1e308, FLOAT_MAX, -FLOAT_MAX, 5e-324, -5e-324, 2**63,
            -(2**63), 10**30, 1e16, float("nan"), float("inf"), -float("inf")]
SPEC = create_app(Room()).openapi()
OPERATIONS = [(method.upper(), path, op) for path, ops in SPEC["paths"].items()
              for method, op in ops.items()]
#: The smallest valid request of each operation that needs one (the rest take {} or nothing).
VALID = {"/api/sweep": {"x_param": "crank_radius_mm", "y_param": "rod_length_mm", "nx": 2,
                        "ny": 2},
         "/api/synthesize": {"target_pp_deg": 20.0}}
VALID["/api/sweeps"] = VALID["/api/sweep"]


def schema_of(node: dict) -> dict:
    """`node` with its $ref resolved."""
    while "$ref" in node:
        node = SPEC["components"]["schemas"][node["$ref"].rsplit("/", 1)[1]]
    return node


def alternatives(node: dict) -> list[dict]:
    node = schema_of(node)
    return [schema_of(n) for n in node.get("anyOf", [])] or [node]


def value_for(node: dict) -> st.SearchStrategy:
    """Values of a property: its choices, its bounds and past them, extreme and non-finite
    numbers, lists of those, and (less often) anything JSON."""
    options = []
    for alt in alternatives(node):
        if "enum" in alt:
            options.append(st.sampled_from(alt["enum"]))
        kind = alt.get("type")
        if kind in ("number", "integer"):
            lo, hi = alt.get("minimum", -1e3), alt.get("maximum", 1e3)
            near = (st.integers(int(lo), int(min(hi, lo + 64))) if kind == "integer"
                    else st.floats(lo, hi))
            options += [st.sampled_from([lo, hi, *EXTREMES]), near]
        elif kind == "array":
            options.append(st.lists(st.sampled_from(EXTREMES) | st.floats(), max_size=5))
        elif kind == "boolean":
            options.append(st.booleans())
    return st.one_of(*options, json_values)


def query_text(node: dict) -> st.SearchStrategy:
    return st.one_of(value_for(node).map(lambda v: v if isinstance(v, str) else json.dumps(v)),
                     st.text(max_size=12), st.floats().map(repr))


def body_properties(op: dict) -> tuple[dict, list[str]]:
    body = op.get("requestBody", {}).get("content", {}).get("application/json", {})
    schema = schema_of(body["schema"]) if body else {}
    return schema.get("properties", {}), schema.get("required", [])


def request_strategy(op: dict) -> st.SearchStrategy:
    props, required = body_properties(op)
    params = [p for p in op.get("parameters", []) if p["in"] == "query"]
    body = st.fixed_dictionaries({n: value_for(props[n]) for n in required},
                                 optional={n: value_for(p) for n, p in props.items()
                                           if n not in required}) if props else st.none()
    query = st.lists(st.one_of(*[st.tuples(st.just(p["name"]), query_text(p["schema"]))
                                 for p in params]), max_size=4) if params else st.just([])
    return st.tuples(body, query, st.text(max_size=20))


def call(client, method: str, path: str, body, query, job_id: str = "x"):
    url = path.replace("{job_id}", quote(job_id, safe="") or "x")
    if query:
        url += "?" + urlencode(query)
    content = None if body is None else json.dumps(body).encode()
    return client.request(method, url, content=content,
                          headers={"content-type": "application/json"})


IDS = [f"{m} {p}" for m, p, _ in OPERATIONS]


@pytest.mark.slow
@pytest.mark.parametrize("method, path, op", OPERATIONS, ids=IDS)
def test_every_operation_of_the_schema_never_fails(client, method, path, op):
    @given(request=request_strategy(op))
    def fuzz(request):
        check(call(client, method, path, *request))

    fuzz()


@pytest.mark.slow
@pytest.mark.parametrize("method, path, op", OPERATIONS, ids=IDS)
def test_every_number_of_the_schema_at_its_extremes_never_fails(client, method, path, op):
    """Each numeric field alone at each extreme on a valid request, and each min/max pair at
    opposite extremes (the overflow of an axis from -1e308 to 1e308)."""
    props, _ = body_properties(op)
    params = {p["name"]: p["schema"] for p in op.get("parameters", []) if p["in"] == "query"}
    base = VALID.get(path, {} if props else None)
    numeric = [n for n, p in {**props, **params}.items()
               if any(a.get("type") in ("number", "integer", "array") for a in alternatives(p))]
    for name in numeric:
        for value in EXTREMES:
            if name in props:
                check(call(client, method, path, {**base, name: value}, []))
            else:
                check(call(client, method, path, base, [(name, repr(value))]))
    for low in (n for n in props if n.endswith("_min")):
        high = low.removesuffix("_min") + "_max"
        for lo, hi in ((-1e308, 1e308), (-FLOAT_MAX, FLOAT_MAX), (0, FLOAT_MAX)):
            check(call(client, method, path, {**base, low: lo, high: hi}, []))
