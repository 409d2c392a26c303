"""The lesson is true for the design shown: the law that applies, with that design's numbers,
agreeing with what the solved cycle shows (issue 8, point 4)."""

from __future__ import annotations

import math
import re

import pytest
from hypothesis import given
from hypothesis import strategies as st

from app.kinematics import PRESETS, DesignError, solve
from app.viewer.lessons import lesson


def shown(design):
    return solve(design, require=False)


def numbers_after(text: str, label: str) -> float:
    """The first number after `label` in the lesson (bold marks removed)."""
    plain = text.replace("**", "")
    found = re.search(re.escape(label) + r"\s*([-+]?\d+(?:\.\d+)?)", plain)
    assert found, (label, plain)
    return float(found.group(1))


def test_paper_prototype_is_the_perpendicular_hinge_law_2_delta():
    cycle = solve(PRESETS["paper-prototype"])
    text = lesson(cycle)
    assert text.startswith("**Perpendicular hinge")
    delta = PRESETS["paper-prototype"].tilt_deg
    assert numbers_after(text, "2δ =") == pytest.approx(2 * delta, abs=0.006)
    assert numbers_after(text, "2δ =") == pytest.approx(cycle.summary.flap_pp_deg, abs=0.006)
    assert "crank radius 1.50 mm" in text.replace("**", "") and "rod length 9.618 mm" in \
        text.replace("**", "")
    assert "leaf" in text and "c2 offset Δ = 1 mm" in text.replace("**", "")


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
    assert f"up {up:.1f} %" in text.replace("**", "") and "quick return" in text


def test_figure_eight_says_why_the_trail_crosses_itself():
    design = PRESETS["figure-eight"]
    cycle = solve(design)
    assert cycle.summary.trail_shape == "figure-eight"
    plain = lesson(cycle).replace("**", "")
    assert "hinge offset b = 2 mm" in plain and "c2 offset Δ = 0 mm" in plain
    limit = abs(design.hinge_offset_mm) * math.tan(math.radians(design.tilt_deg))
    assert numbers_after(plain, "|Δ| < |b| tan δ =") == pytest.approx(limit, abs=5e-4)
    assert "Expected: figure-of-eight" in plain and "shown: figure-of-eight" in plain


def test_planar_reading_is_the_slotted_lever_law():
    design = PRESETS["planar-reading"]
    cycle = solve(design)
    plain = lesson(cycle).replace("**", "")
    assert plain.startswith("Planar reading: a crank and a slotted lever")
    assert "2δ" not in plain and "idle slide" in plain
    assert numbers_after(plain, "asin((L1 − e) / D) =") == pytest.approx(
        cycle.summary.flap_pp_deg, abs=0.006)


def test_table_1_says_why_it_locks_with_the_shuttle_it_shows():
    cycle = shown(PRESETS["table-1-literal"])
    plain = lesson(cycle).replace("**", "")
    assert plain.startswith("Table 1 taken literally cannot flap")
    assert numbers_after(plain, "shuttles") == pytest.approx(cycle.summary.slide_stroke_mm[2],
                                                             abs=0.006)


def test_a_hinge_below_the_tilt_is_the_spinning_output():
    cycle = shown(PRESETS["paper-prototype"].replace(hinge_angle_deg=5.0))
    plain = lesson(cycle).replace("**", "")
    assert plain.startswith("Hinge below the tilt: the output spins")
    assert "output-rotates" in plain


def test_a_stroke_beyond_the_limit_says_which_joint_and_how_it_is_drawn():
    cycle = shown(PRESETS["paper-prototype"].replace(crank_radius_mm=4.9))
    (failure,) = cycle.failures
    plain = lesson(cycle).replace("**", "")
    assert f"Joint {failure.joint}" in plain and "in red" in plain


@pytest.mark.parametrize("name", list(PRESETS))
def test_every_preset_has_a_lesson_with_its_own_numbers(name):
    design = PRESETS[name]
    text = lesson(shown(design)).replace("**", "")
    assert f"{design.crank_radius_mm:.2f} mm" in text
    assert "_mm" not in text and "_deg" not in text          # words, not code names


@given(crank=st.floats(0.3, 3.0), hinge=st.floats(20.0, 90.0))
def test_the_spatial_law_matches_the_cycle_wherever_it_applies(crank, hinge):
    design = PRESETS["paper-prototype"].replace(crank_radius_mm=round(crank, 2),
                                               hinge_angle_deg=round(hinge * 2) / 2,
                                               stroke_limit_mm=10.0)
    try:
        cycle = solve(design)
    except DesignError:
        return
    plain = lesson(cycle).replace("**", "")
    law = ("2δ =" if design.hinge_angle_deg == 90.0 else "ψmax =")
    value = numbers_after(plain, law) * (1 if law == "2δ =" else 2)
    assert value == pytest.approx(cycle.summary.flap_pp_deg, abs=0.011)


@pytest.mark.parametrize("hinge", [90.0, 60.0, 30.0])
def test_table_1_shuttle_law_is_what_the_frame_does(hinge):
    design = PRESETS["table-1-literal"].replace(hinge_angle_deg=hinge)
    cycle = shown(design)
    plain = lesson(cycle).replace("**", "")
    assert numbers_after(plain, "2 L1 / sin γ =") == pytest.approx(
        cycle.summary.slide_stroke_mm[2], abs=0.006)
