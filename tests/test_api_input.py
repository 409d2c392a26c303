"""Malformed input gets a 4xx with a reason: query parameters read by the JSON body's schema
(ASCII decimal numbers only), GET /api/jacobian reading the design it names, the Allow header
of every path, and sweep grids that overflow."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st
from web_helpers import assert_page, assert_reason

from app.kinematics import PRESETS, DesignError, parameter_range
from app.kinematics.analysis import jacobian_at
from app.web.api.analysis import jacobian_dict
from app.web.query import ascii_integer, ascii_number
from app.web.share import design_from_query

PROTOTYPE = PRESETS["paper-prototype"]
XY = {"x_param": "crank_radius_mm", "y_param": "rod_length_mm"}
NOT_ASCII_DECIMAL = ["1_2", "١٢", "１２", "²", "NaN", "nan", "inf", "-Infinity", "0x10",
                     "0b1", " 2", "2 ", "2\u00a0", "2,5", "", "+", "1e", "e5", "--1", "2.5.1"]


def oracle_number(text: str) -> float | None:
    """What an ASCII decimal number means, by Python's float() restricted to ASCII digits,
    a sign, a point and an exponent (no spaces, underscores, nan, inf or other scripts)."""
    if not text or any(c not in "0123456789+-.eE" for c in text):
        return None
    try:
        return float(text)
    except ValueError:
        return None


# ---------------------------------------------------------------- the number grammar


@pytest.mark.parametrize("text", NOT_ASCII_DECIMAL)
def test_only_ascii_decimal_text_is_a_number(text):
    assert ascii_number(text) == text and ascii_integer(text) == text


@pytest.mark.parametrize("text, number", [("2", 2.0), ("-0.5", -0.5), ("+2", 2.0), (".5", 0.5),
                                          ("5.", 5.0), ("1e3", 1000.0), ("2E-1", 0.2)])
def test_ascii_decimal_text_is_its_number(text, number):
    assert ascii_number(text) == number


@pytest.mark.parametrize("text, number", [("12", 12), ("-3", -3), ("+7", 7)])
def test_whole_numbers_are_digits_only(text, number):
    assert ascii_integer(text) == number
    assert ascii_integer(text + ".0") == text + ".0"
    assert ascii_integer("9" * 31) == "9" * 31        # no huge-int parsing on a query


@given(text=st.text(max_size=12) | st.sampled_from(NOT_ASCII_DECIMAL)
       | st.floats(allow_nan=True).map(repr))
def test_a_share_link_number_is_accepted_iff_ascii_decimal_and_in_range(text):
    rng = parameter_range("crank_radius_mm")
    expected = oracle_number(text)
    accepted = expected is not None and math.isfinite(expected) \
        and rng.min <= expected <= rng.max
    try:
        design = design_from_query({"crank_radius_mm": text})
    except DesignError as err:
        assert not accepted and err.reason == "invalid-parameter", (text, err)
        assert err.parameter == "crank_radius_mm"
    else:
        assert accepted and design.crank_radius_mm == expected


# ---------------------------------------------------------------- every GET query


QUERIES = [("/api/export/cycle.csv", "samples"), ("/api/export/cycle.json", "samples"),
           ("/api/export/mechanism.stl", "crank_deg"), ("/api/export/mechanism.glb", "crank_deg"),
           ("/api/export/cycle.html", "seconds"), ("/api/jacobian", "crank_deg")]


@pytest.mark.parametrize("path, own", QUERIES)
@pytest.mark.parametrize("text", ["1_2", "١", "NaN", "inf", "0x10", " 1"])
def test_design_and_route_parameters_in_a_query_are_ascii_numbers(client, path, own, text):
    assert_reason(client.get(f"{path}?crank_radius_mm={text}"), 422, "invalid-parameter",
                  "crank_radius_mm")
    assert_reason(client.get(f"{path}?{own}={text}"), 422, "invalid-parameter", own)


@pytest.mark.parametrize("path, own", QUERIES)
def test_queries_refuse_unknown_and_repeated_names(client, path, own):
    assert_reason(client.get(f"{path}?colour=red"), 422, "invalid-parameter", "colour")
    assert_reason(client.get(f"{path}?{own}=1&{own}=2"), 422, "invalid-parameter", own)


def test_share_link_takes_exact_choice_names(client, shared):
    assert_page(client.get("/share?reading=%20open"), 422, "invalid-parameter", "reading")
    assert shared.snapshot.generation == 0


def test_export_route_fields_are_whole_numbers_where_the_body_says_so(client):
    assert_reason(client.get("/api/export/cycle.csv?samples=24.0"), 422, "invalid-parameter",
                  "samples")
    assert client.get("/api/export/cycle.csv?samples=24").status_code == 200


def test_query_parameters_are_documented_like_the_body(client):
    spec = client.get("/openapi.json").json()
    body = spec["components"]["schemas"]["JacobianRequest"]["properties"]
    query = {p["name"]: p for p in spec["paths"]["/api/jacobian"]["get"]["parameters"]}
    assert query.keys() == body.keys()
    assert query["crank_radius_mm"]["schema"]["maximum"] == body["crank_radius_mm"]["maximum"]
    assert query["crank_deg"]["in"] == "query"
    csv = {p["name"] for p in spec["paths"]["/api/export/cycle.csv"]["get"]["parameters"]}
    assert {"preset", "crank_radius_mm", "samples"} <= csv


# ---------------------------------------------------------------- GET /api/jacobian


def test_get_jacobian_reads_the_design_in_its_query(client):
    body = client.get("/api/jacobian?crank_radius_mm=2&crank_deg=30").json()
    assert body == jacobian_dict(jacobian_at(PROTOTYPE.replace(crank_radius_mm=2.0), 30.0))
    assert body == client.post("/api/jacobian", json={"crank_radius_mm": 2.0,
                                                      "crank_deg": 30.0}).json()


def test_get_jacobian_without_design_parameters_is_the_shared_design(client, shared):
    shared.propose(rod_length_mm=8.0)
    plain = client.get("/api/jacobian?crank_deg=10").json()
    assert plain == jacobian_dict(jacobian_at(shared.design, 10.0))
    changed = client.get("/api/jacobian?from_shared=true&crank_radius_mm=2&crank_deg=10")
    assert changed.json() == jacobian_dict(jacobian_at(shared.design.replace(
        crank_radius_mm=2.0), 10.0))


def test_get_jacobian_refuses_what_the_post_body_refuses(client):
    assert_reason(client.get("/api/jacobian?crank_radius_mm=NaN"), 422, "invalid-parameter",
                  "crank_radius_mm")
    assert_reason(client.get("/api/jacobian?crank_deg=361"), 422, "invalid-parameter",
                  "crank_deg")
    assert_reason(client.get("/api/jacobian?from_shared=yes"), 422, "invalid-parameter",
                  "from_shared")
    assert_reason(client.get("/api/jacobian?preset=figure-eight&from_shared=true"), 422,
                  "invalid-parameter", "from_shared")


# ---------------------------------------------------------------- methods


@pytest.mark.parametrize("path, allowed", [("/api/design", "GET, HEAD, PUT, OPTIONS"),
                                           ("/api/jacobian", "GET, HEAD, POST, OPTIONS"),
                                           ("/api/solve", "POST, OPTIONS"),
                                           ("/static/style.css", "GET, HEAD, OPTIONS")])
def test_options_and_405_name_every_method_of_the_path(client, path, allowed):
    options = client.options(path)
    assert options.status_code == 204 and options.headers["allow"] == allowed
    refused = client.request("DELETE", path)
    assert_reason(refused, 405, "method-not-allowed")
    assert refused.headers["allow"] == allowed and "DELETE" in refused.json()["message"]


def test_every_documented_method_is_in_the_allow_header(client):
    paths = client.get("/openapi.json").json()["paths"]
    for template, operations in paths.items():
        path = template.replace("{job_id}", "0123456789abcdef")
        allow = client.options(path).headers["allow"].split(", ")
        assert {m.upper() for m in operations} <= set(allow), (path, allow)


def test_options_on_an_unknown_path_is_404(client):
    assert_reason(client.options("/api/nothing"), 404, "not-found")


# ---------------------------------------------------------------- sweep grids


@pytest.mark.parametrize("route", ["/api/sweep", "/api/sweeps"])
@pytest.mark.parametrize("axis", ["x", "y"])
def test_a_grid_whose_values_overflow_is_422_at_once(client, route, axis):
    body = {**XY, f"{axis}_min": -1e308, f"{axis}_max": 1e308}
    refused = assert_reason(client.post(route, json=body), 422, "invalid-parameter",
                            f"{axis}_max")
    assert "too far apart" in refused["message"]
