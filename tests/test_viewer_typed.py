"""Text typed into a number box, read strictly and refused by name (issue 20 point 4,
issue 21 point 4): "2e0" is 2, never 20; "1,7" is refused, never 17; an empty box says so."""

from __future__ import annotations

import json

import pytest
from hypothesis import given
from hypothesis import strategies as st

from app.kinematics import DesignError
from app.viewer.typed import parse_payload, typed_number


@pytest.mark.parametrize("text, value", [("2e0", 2.0), ("1.7", 1.7), (" 3 ", 3.0),
                                         ("-.5", -0.5), ("1E1", 10.0), ("+4.", 4.0)])
def test_a_number_in_plain_notation_is_that_number(text, value):
    assert typed_number("crank radius", text) == value


@pytest.mark.parametrize("text, words", [
    ("1,7", "write decimals with a point, as in 1.7"),
    ("abc", "'abc' is not a number: the crank radius box takes a number"),
    ("", "The crank radius box was left empty"),
    ("   ", "The crank radius box was left empty"),
    ("inf", "'inf' is not a number"), ("nan", "'nan' is not a number"),
    ("1_0", "'1_0' is not a number"), ("0x10", "'0x10' is not a number"),
    ("1e999", "'1e999' is not a number"),
])
def test_anything_else_is_refused_naming_what_was_typed(text, words):
    with pytest.raises(DesignError) as caught:
        typed_number("crank radius", text)
    assert caught.value.reason == "invalid-parameter" and words in caught.value.message
    assert "crank_radius" not in caught.value.message


@given(st.text(max_size=12))
def test_any_text_is_a_finite_number_or_a_named_refusal(text):
    try:
        value = typed_number("rod length", text)
    except DesignError as err:
        assert err.reason == "invalid-parameter"
        assert repr(text) in err.message or "left empty" in err.message
    else:
        assert value == float(text.strip()) and "," not in text


def test_the_channel_payload_is_read_or_ignored():
    payload = json.dumps({"uuid": "u-1", "text": "abc", "nonce": 1})
    assert parse_payload(payload) == ("u-1", "abc")
    for bad in ("", "not json", "[1]", json.dumps({"uuid": 3, "text": "x"}), None, 5):
        assert parse_payload(bad) is None
    assert len(parse_payload(json.dumps({"uuid": "u", "text": "9" * 500}))[1]) == 60
