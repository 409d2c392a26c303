"""The lesson is true for the design shown: the law that applies, with that design's numbers,
and no split, amplitude or trail shape the readouts beside it contradict (issues 8 and 21).

A bold figure in a lesson is a claim about the screen (app/viewer/lessons.py): the property
tests read every bold split, every bold "... peak-to-peak" amplitude and every bold trail shape
and compare them with the summary the readouts print, over the presets and random designs.
"""

from __future__ import annotations

import math
import re

import pytest
from hypothesis import assume, event, given, reject
from hypothesis import strategies as st

from app.kinematics import PRESETS, DesignError, parameter_range, solve
from app.viewer.lessons import lesson
from app.viewer.text import readouts

SHAPES = {"plain arc": "arc", "leaf": "leaf", "figure-of-eight": "figure-eight"}


def shown(design):
    return solve(design, require=False)


def plain(text: str) -> str:
    return text.replace("**", "")


def numbers_after(text: str, label: str) -> float:
    """The first number after `label` in the lesson (bold marks removed)."""
    found = re.search(re.escape(label) + r"\s*([-+]?\d+(?:\.\d+)?)", plain(text))
    assert found, (label, plain(text))
    return float(found.group(1))


def pct(fraction: float) -> str:
    return f"{100 * fraction:.1f}"


def claims(text: str) -> dict[str, list[str]]:
    """Every bold claim about the screen: splits (%), amplitudes (deg pp) and trail shapes."""
    return {
        "split": re.findall(r"\*\*(-?\d+(?:\.\d+)?) %\*\*", text),
        "up_down": re.findall(r"up \*\*(\d+\.\d) %\*\* / down \*\*(\d+\.\d) %\*\*", text),
        "amplitude": re.findall(r"\*\*(-?\d+(?:\.\d+)?)°\*\* peak-to-peak", text),
        "shape": [w for w in re.findall(r"\*\*([a-z -]+)\*\*", text) if w in SHAPES],
    }


def assert_agrees_with_readouts(cycle) -> None:
    """No lesson sentence states a split, an amplitude or a trail the readouts contradict."""
    s, text = cycle.summary, lesson(cycle)
    screen = plain(readouts(cycle))
    said = claims(text)
    for value in said["split"]:
        assert value in (pct(s.upstroke_fraction), pct(s.downstroke_fraction)), (value, text)
        assert f"{value} %" in screen
    for up, down in said["up_down"]:
        assert (up, down) == (pct(s.upstroke_fraction), pct(s.downstroke_fraction)), text
    for value in said["amplitude"]:
        assert value == f"{s.flap_pp_deg:.2f}", (value, text)
        assert f"peak-to-peak {value}°" in screen
    for word in said["shape"]:
        assert SHAPES[word] == s.trail_shape, (word, text)
    for word, shape in SHAPES.items():                # "To leading order: a leaf" etc.
        if f"To leading order: a {word}." in text:
            assert shape == s.trail_shape, text
    if re.search(r"(?<!no longer )take equal time|equal strokes", text):
        assert pct(s.upstroke_fraction) == pct(s.downstroke_fraction), text
    assert not re.search(r"-0\.0+\b(?!\d)", plain(text)), text       # no "-0.000"
    assert "_mm" not in text and "_deg" not in text                  # words, not code names


def test_paper_prototype_is_the_perpendicular_hinge_law_2_delta():
    cycle = solve(PRESETS["paper-prototype"])
    text = lesson(cycle)
    assert text.startswith("**Perpendicular hinge")
    delta = PRESETS["paper-prototype"].tilt_deg
    assert numbers_after(text, "2δ =") == pytest.approx(2 * delta, abs=0.006)
    assert numbers_after(text, "2δ =") == pytest.approx(cycle.summary.flap_pp_deg, abs=0.006)
    assert "crank radius 1.50 mm" in plain(text) and "rod length 9.618 mm" in plain(text)
    assert "**leaf**" in text and "c2 offset Δ = 1 mm" in plain(text)


def test_quick_return_is_the_inclined_hinge_law_not_2_delta():
    design = PRESETS["quick-return"]
    cycle = solve(design)
    text = lesson(cycle)
    assert "hinge at 90" not in text and "2δ" not in text
    assert text.startswith("**Inclined hinge (hinge angle γ = 30°)")
    law = 2 * math.degrees(math.asin(math.sin(math.radians(design.tilt_deg))
                                     / math.sin(math.radians(design.hinge_angle_deg))))
    assert numbers_after(text, "ψmax =") * 2 == pytest.approx(law, abs=0.011)
    assert law == pytest.approx(cycle.summary.flap_pp_deg, abs=0.01)
    up = 100 * cycle.summary.upstroke_fraction
    assert f"up {up:.1f} %" in plain(text) and "quick return" in text


def test_quick_return_says_why_its_trail_is_a_leaf_and_claims_no_plain_arc():
    """Issue 21: it said "Expected: plain arc; shown: leaf" and never said why."""
    cycle = solve(PRESETS["quick-return"])
    assert cycle.summary.trail_shape == "leaf"
    text = plain(lesson(cycle))
    assert "plain arc" not in text and "Expected" not in text
    assert "predicts nothing" in text and "hinge angle γ is 30°" in text
    assert "frame width 2 mm" in text and "the trail is a leaf" in text
    # the frame width is what opens it: the same hinge with c2 on c3 traces a plain arc
    closed = solve(PRESETS["quick-return"].replace(frame_width_mm=0.0))
    assert closed.summary.trail_shape == "arc"
    assert "the trail is a plain arc" in plain(lesson(closed))


def test_figure_eight_says_why_the_trail_crosses_itself():
    design = PRESETS["figure-eight"]
    cycle = solve(design)
    assert cycle.summary.trail_shape == "figure-eight"
    text = plain(lesson(cycle))
    assert "hinge offset b = 2 mm" in text and "c2 offset Δ = 0 mm" in text
    limit = abs(design.hinge_offset_mm) * math.tan(math.radians(design.tilt_deg))
    assert numbers_after(text, "|Δ| < |b| tan δ =") == pytest.approx(limit, abs=5e-4)
    assert "To leading order: a figure-of-eight" in text
    assert "the trail is a figure-of-eight" in text


def test_planar_reading_is_the_slotted_lever_law():
    design = PRESETS["planar-reading"]
    cycle = solve(design)
    text = plain(lesson(cycle))
    assert text.startswith("Planar reading: a crank and a slotted lever")
    assert "2δ" not in text and "idle slide" in text
    assert numbers_after(text, "asin((L1 − e) / D) =") == pytest.approx(
        cycle.summary.flap_pp_deg, abs=0.006)


def test_planar_reading_returns_quickly_with_the_slot_through_the_hinge():
    """Issue 21: the lesson said "equal strokes" beside a 55.0 % / 45.0 % readout. A crank
    and slotted lever with e = 0 spends (180 +- 2 asin(L1 / D)) / 360 of the turn per stroke."""
    design = PRESETS["planar-reading"]
    assert design.frame_width_mm + design.rod_offset_mm == 0.0
    cycle = solve(design)
    text = plain(lesson(cycle))
    swing = 2 * math.degrees(math.asin(design.crank_radius_mm / design.rod_length_mm))
    slow, quick = (180 + swing) / 360, (180 - swing) / 360
    assert max(cycle.summary.upstroke_fraction, cycle.summary.downstroke_fraction) == \
        pytest.approx(slow, abs=1e-3)
    assert f"{pct(slow)} % and {pct(quick)} %" in text
    assert "equal" not in text and "returns quickly even with the slot through the hinge" \
        in text
    assert "the trail is a plain arc" in text


def test_table_1_says_why_it_locks_with_the_shuttle_it_shows():
    cycle = shown(PRESETS["table-1-literal"])
    text = plain(lesson(cycle))
    assert text.startswith("Table 1 taken literally cannot flap")
    assert numbers_after(text, "shuttles") == pytest.approx(cycle.summary.slide_stroke_mm[2],
                                                            abs=0.006)


def test_a_hinge_below_the_tilt_is_the_spinning_output():
    cycle = shown(PRESETS["paper-prototype"].replace(hinge_angle_deg=5.0))
    text = plain(lesson(cycle))
    assert text.startswith("Hinge below the tilt: the output spins")
    assert "output-rotates" in text


def test_a_stroke_beyond_the_limit_says_which_joint_and_how_it_is_drawn():
    cycle = shown(PRESETS["paper-prototype"].replace(crank_radius_mm=4.9))
    failure = cycle.failures[0]
    text = plain(lesson(cycle))
    assert f"Joint {failure.joint}" in text and "in red" in text


@pytest.mark.parametrize("name", list(PRESETS))
def test_every_preset_has_a_lesson_with_its_own_numbers(name):
    design = PRESETS[name]
    cycle = shown(design)
    assert f"{design.crank_radius_mm:.2f} mm" in plain(lesson(cycle))
    assert_agrees_with_readouts(cycle)


def test_the_claims_reader_sees_a_contradiction():
    """The property below can fail: a lesson claiming the old "equal" split or another shape
    is caught by the same checks."""
    cycle = solve(PRESETS["planar-reading"])
    s = cycle.summary
    claimed = claims(f"up **50.0 %** / down **50.0 %**, **{s.flap_pp_deg + 1:.2f}°** "
                     "peak-to-peak, the trail is a **leaf**")
    assert claimed["up_down"] == [("50.0", "50.0")] and claimed["shape"] == ["leaf"]
    assert claimed["up_down"][0] != (pct(s.upstroke_fraction), pct(s.downstroke_fraction))
    assert claimed["amplitude"] != [f"{s.flap_pp_deg:.2f}"] and s.trail_shape != "leaf"


def _value(name: str):
    rng = parameter_range(name)
    steps = int(round((rng.max - rng.min) / rng.step))
    return st.integers(0, steps).map(lambda k: round(rng.min + k * rng.step, 6))


#: The parameters that change the motion (the mass, aero and drive ones do not).
MOTION = ("crank_radius_mm", "rod_length_mm", "c1_skew_deg", "c2_offset_mm", "rod_offset_mm",
          "frame_width_mm", "hinge_offset_mm", "hinge_angle_deg", "twist_c1_c2_deg",
          "twist_c2_c3_deg", "stroke_limit_mm")


@st.composite
def designs(draw):
    """A preset with a few of its motion parameters moved anywhere in their slider range."""
    base = PRESETS[draw(st.sampled_from(sorted(PRESETS)))]
    names = draw(st.lists(st.sampled_from(MOTION), min_size=1, max_size=4, unique=True))
    changes = {n: draw(_value(n)) for n in names}
    try:
        return base.replace(**changes)
    except DesignError as err:
        event(f"cannot build: {err.reason}")
        reject()                                # counted, so all-rejected fails the health check


@given(designs())
def test_no_lesson_contradicts_the_readouts_of_a_random_design(design):
    try:
        cycle = shown(design)
    except DesignError as err:
        event(f"cannot turn: {err.reason}")
        assume(False)
    event(f"{design.reading}, {cycle.summary.trail_shape}")
    assert_agrees_with_readouts(cycle)


@given(crank=st.floats(0.3, 3.0), hinge=st.floats(20.0, 90.0))
def test_the_spatial_law_matches_the_cycle_wherever_it_applies(crank, hinge):
    design = PRESETS["paper-prototype"].replace(crank_radius_mm=round(crank, 2),
                                               hinge_angle_deg=round(hinge * 2) / 2,
                                               stroke_limit_mm=10.0)
    try:
        cycle = solve(design)
    except DesignError as err:
        event(f"rejected: {err.reason}")
        assume(False)
    text = lesson(cycle)
    law = ("2δ =" if design.hinge_angle_deg == 90.0 else "ψmax =")
    value = numbers_after(text, law) * (1 if law == "2δ =" else 2)
    assert value == pytest.approx(cycle.summary.flap_pp_deg, abs=0.011)


@pytest.mark.parametrize("hinge", [90.0, 60.0, 30.0])
def test_table_1_shuttle_law_is_what_the_frame_does(hinge):
    design = PRESETS["table-1-literal"].replace(hinge_angle_deg=hinge)
    cycle = shown(design)
    assert numbers_after(lesson(cycle), "2 L1 / sin γ =") == pytest.approx(
        cycle.summary.slide_stroke_mm[2], abs=0.006)
