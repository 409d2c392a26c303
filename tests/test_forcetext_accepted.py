"""The Forces panel's headline never raises for a design the API accepts (issue 17): the
hover synthesis may fail in any way (a `DesignError`, or a root finder that gives up), and
the headline then says there is no answer."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from kin_helpers import designs, workable_designs

from app.forces import solve_forces
from app.kinematics import PRESETS, DesignError
from app.rooms.room import room_cycle
from app.viewer import forces as forces_panel
from app.viewer.forcetext import headline

SAMPLES = 90


@pytest.fixture(autouse=True, scope="module")
def no_hover_delay() -> Iterator[None]:
    """The panel's synthesis waits for a newer design first; not here."""
    delay, forces_panel.HOVER_DELAY_S = forces_panel.HOVER_DELAY_S, 0.0
    yield
    forces_panel.HOVER_DELAY_S = delay


def _accepted(design) -> bool:
    try:
        room_cycle(design, SAMPLES, require=True)          # what the API accepts
        return True
    except DesignError:
        return False


def _hover(design):
    """What the panel's background job hands to the headline: its result or its error."""
    try:
        return forces_panel.ForcesPanel._hover(design, lambda: None)
    except Exception as err:
        return err


@settings(max_examples=25, deadline=None,
          suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
@given(design=st.one_of(workable_designs(), designs()).filter(_accepted))
def test_the_headline_holds_for_every_accepted_design(design):
    forces = solve_forces(design, SAMPLES)
    hover = _hover(design)
    event(type(hover).__name__)
    for shown in (None, hover):
        text = headline(forces, shown)
        assert text.startswith(("**Lift", "**It flies"))


def test_a_solver_that_gives_up_reads_as_no_answer():
    forces = solve_forces(PRESETS["paper-prototype"], SAMPLES)
    text = headline(forces, ValueError("f(a) and f(b) must have different signs"))
    assert "To hover: no answer (no-solution)" in text and "f(a)" not in text
