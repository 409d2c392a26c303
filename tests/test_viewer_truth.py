"""The screen never disagrees with the design (issue 8, point 2), in the headless GUI.

A viewer on a fresh `Room`, with a browser stand-in on viser's websocket
(`SocketBrowser`: it sends values as the page does and keeps what the server tells it).
Random sequences of the actions a person takes (a slider from the page or from Python, a
preset, Reset, the reading, a share link, an API change, a synthesis), valid and invalid,
and after each: every widget, the preset box, Reset, the lesson, the readouts, the status,
the plots and the trails show the room's design, and so does the page that sent the change.
"""

from __future__ import annotations

import html
import math
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from viser import GuiEvent
from web_helpers import SocketBrowser, wait_for

from app.export.names import design_label
from app.kinematics import PRESETS, READINGS, DesignError, parameter_range
from app.kinematics.design import numeric_names
from app.rooms import Room
from app.viewer import start_viewer
from app.viewer.compare import chart_data
from app.viewer.gui import preset_box, reset_target, to_gui
from app.viewer.lessons import lesson
from app.viewer.plots import PLOTS
from app.viewer.scene import trail_samples, trail_segments
from app.viewer.text import readouts, status, tried_words

PROTOTYPE = PRESETS["paper-prototype"]
SETTLE_S = 0.03          # the viewer's quiet time before it resends every widget (tests only)
WAIT_S = 10.0


@pytest.fixture(scope="module")
def lab():
    viewer = start_viewer(Room(PROTOTYPE), draw_unwatched=True)
    assert viewer.wait_idle(30.0)
    viewer.settle_s = SETTLE_S
    page = SocketBrowser(viewer.address)
    wait_for(lambda: viewer.server.get_clients(), what="the socket page to connect")
    try:
        yield viewer, page
    finally:
        page.close()
        viewer.stop()


# ---------------------------------------------------------------- what must hold

def assert_screen_is_the_design(viewer, refused: str | None = None) -> None:
    """Every widget and every view of the viewer shows the shared design."""
    assert viewer.room.wait_idle(WAIT_S)
    snap = viewer.room.snapshot
    design, cycle, g = snap.design, snap.cycle, viewer.gui
    assert viewer.generation == snap.generation
    for name, handle in g.params.items():
        assert handle.value == to_gui(name, getattr(design, name)), name
        assert handle.disabled == (name not in design.active_parameters()), name
    value, options = preset_box(design)
    assert g.preset.value == value and tuple(g.preset.options) == options
    assert g.reset.label == f"Reset to {reset_target(design)}"
    assert g.lesson.content == lesson(cycle)
    assert g.readouts.content == readouts(cycle)
    if refused is None:
        assert g.status.content == status(cycle, snap.generation, design_label(design))
    else:
        assert f"Refused: {html.escape(refused)}" in g.status.content
    for key, spec in PLOTS.items():
        for got, want in zip(g.plots[key].data, chart_data(spec, cycle, None)):
            assert np.allclose(got, want), key
    every = trail_samples(cycle.samples)
    assert np.allclose(viewer.scene.trails["wing"].points,
                       trail_segments(cycle.wing_tip_mm[every]), atol=1e-3)
    assert viewer.scene.cycle is cycle


def assert_page_shows_the_design(viewer, page) -> None:
    """The socket page's widgets end on the server's values (the design), sender included."""
    handles = [*viewer.gui.params.values(), viewer.gui.preset]
    wait_for(lambda: all(page.shows(h) == h.value for h in handles), timeout=WAIT_S)
    wrong = [(h.label, page.shows(h), h.value) for h in handles if page.shows(h) != h.value]
    assert wrong == [], "the page shows another value than the design"


def settle(viewer, since: float) -> None:
    """Wait until every browser change received after `since` is handled and resent."""
    wait_for(lambda: viewer.settled_at >= since, what="the viewer to settle", timeout=WAIT_S)


# ---------------------------------------------------------------- actions

SLIDERS = tuple(numeric_names())


@st.composite
def slider_values(draw):
    """(parameter, value): on the slider's grid, or out of its range, or not a number."""
    name = draw(st.sampled_from(SLIDERS))
    rng = parameter_range(name)
    kind = draw(st.sampled_from(["grid", "grid", "grid", "outside", "huge", "text", "nan"]))
    if kind == "grid":
        steps = round((rng.max - rng.min) / rng.step)
        return name, round(rng.min + draw(st.integers(0, steps)) * rng.step, 6)
    if kind == "outside":
        return name, rng.max + rng.step * draw(st.integers(1, 20))
    if kind == "huge":
        return name, 1e9
    if kind == "nan":
        return name, math.nan
    return name, draw(st.sampled_from(["abc", "", "2"]))


ACTIONS = st.one_of(
    st.tuples(st.just("slider"), slider_values(), st.booleans()),       # from the page?
    st.tuples(st.just("preset"), st.sampled_from([*PRESETS, "no-such-preset"]), st.booleans()),
    st.tuples(st.just("reset"), st.none(), st.just(False)),
    st.tuples(st.just("reading"), st.sampled_from([*READINGS, "curved"]), st.booleans()),
    st.tuples(st.just("api"), st.sampled_from(list(PRESETS)), st.just(False)),
    st.tuples(st.just("share"), st.sampled_from(list(PRESETS)), st.just(False)),
)


def act(viewer, page, action) -> tuple[str | None, bool]:
    """Do one action and wait until the room has solved and drawn what it offered (the
    coalesced path: a page's values go through `Room.offer`); returns (the words a refusal
    of it names, whether it must be refused)."""
    out = _act(viewer, page, action)
    assert viewer.room.wait_idle(WAIT_S), "the room did not settle"
    return out


def _act(viewer, page, action) -> tuple[str | None, bool]:
    """Do one action; returns (the words a refusal of it names, whether it must be refused).

    A value no widget can hold must be refused; a valid one may be refused too (a design
    that cannot turn), and then the banner names it the same way.
    """
    kind, arg, from_page = action
    g = viewer.gui
    since = time.monotonic()
    if kind == "slider":
        name, value = arg
        handle, tried = g.params[name], tried_words(name, value)
        rng = parameter_range(name)
        must = not (isinstance(value, float) and math.isfinite(value)
                    and rng.min <= value <= rng.max)
        if not from_page and isinstance(value, str):
            return None, False                # Python cannot assign text to a slider
    elif kind in ("preset", "reading"):
        handle = g.preset if kind == "preset" else g.params["reading"]
        value = arg
        tried = f"preset {arg!r}" if arg not in PRESETS and kind == "preset" else (
            f"preset {arg}" if kind == "preset" else tried_words("reading", arg))
        must = arg not in (PRESETS if kind == "preset" else READINGS)
    else:
        handle = None
    if handle is not None:
        if from_page:
            page.send(handle, value)
            settle(viewer, since)
        else:
            handle.value = value
        return tried, must
    if kind == "reset":
        click(g.reset)
    elif kind == "api":                       # PUT /api/design {"preset": ...}: rejects failing
        viewer.room.try_propose(PRESETS[arg], source="api")
    elif kind == "share":                     # a share link: opens failing designs failing
        viewer.room.try_propose(PRESETS[arg], source="share", require=False)
    return None, False


def click(button) -> None:
    """A click from Python (no browser), as viser runs a button's callbacks."""
    for callback in button._impl.update_cb:
        callback(GuiEvent(client=None, client_id=None, target=button))


@settings(max_examples=25, deadline=None)
@given(actions=st.lists(ACTIONS, min_size=1, max_size=7))
def test_random_actions_leave_every_widget_on_the_design(lab, actions):
    viewer, page = lab
    viewer.room.propose(PROTOTYPE.replace(crank_hz=37.0), source="test reset")
    viewer.room.propose(PROTOTYPE, source="test reset")       # a change: no refusal shown
    shown_refusal = None
    for action in actions:
        before = viewer.room.snapshot
        tried, must_refuse = act(viewer, page, action)
        refused = tried is not None and \
            f"Refused: {html.escape(tried)}" in viewer.gui.status.content
        assert refused or not must_refuse, (action, viewer.gui.status.content)
        if refused:
            assert viewer.room.snapshot is before          # a refusal changes nothing
            shown_refusal = tried
        elif viewer.room.snapshot is not before:
            shown_refusal = None                             # the next change clears it
        assert_screen_is_the_design(viewer, refused=shown_refusal)
        if action[2]:
            assert_page_shows_the_design(viewer, page)


# ---------------------------------------------------------------- single facts

def test_a_huge_value_from_a_page_is_refused_named_and_never_shown(lab):
    viewer, page = lab
    viewer.room.propose(PROTOTYPE, source="test reset")
    handle = viewer.gui.params["crank_radius_mm"]
    with SocketBrowser(viewer.address) as other:
        wait_for(lambda: other.shows(handle) == 1.5, what="the other page's slider")
        since = time.monotonic()
        page.send(handle, 1e9)
        settle(viewer, since)
        assert viewer.room.design.crank_radius_mm == 1.5 and handle.value == 1.5
        assert "Refused: crank radius 1e+09 mm" in viewer.gui.status.content
        assert "outside the range this lab covers (0.2 to 5 mm)" in viewer.gui.status.content
        assert_page_shows_the_design(viewer, page)
        assert other.shows(handle) == 1.5        # never told of 1e9


@pytest.mark.parametrize("widget, value, words", [
    ("crank_radius_mm", "abc", "crank radius 'abc'"),
    ("preset", "no-such-preset", "preset 'no-such-preset'"),
    ("reading", "curved", "reading curved"),
    ("branch", "+3", "branch +3"),
])
def test_malformed_values_from_a_page_are_refused_with_a_reason(lab, widget, value, words):
    viewer, page = lab
    viewer.room.propose(PROTOTYPE, source="test reset")
    g = viewer.gui
    handle = g.preset if widget == "preset" else g.params[widget]
    since = time.monotonic()
    page.send(handle, value)
    settle(viewer, since)
    text = g.status.content
    assert f"Refused: {html.escape(words)}" in text and "invalid-parameter" in text
    assert viewer.room.design == PROTOTYPE
    assert_screen_is_the_design(viewer, refused=words)
    assert_page_shows_the_design(viewer, page)


def test_a_rejected_value_from_a_page_snaps_back_in_that_page(lab):
    viewer, page = lab
    viewer.room.propose(PROTOTYPE.replace(twist_c1_c2_deg=45.0), source="test")
    handle = viewer.gui.params["twist_c2_c3_deg"]
    since = time.monotonic()
    page.send(handle, 45.0)                    # c2 can no longer bridge c1 and c3
    settle(viewer, since)
    assert viewer.room.design.twist_c2_c3_deg == 90.0
    assert "Refused: c2-c3 angle 45 deg" in viewer.gui.status.content
    assert_page_shows_the_design(viewer, page)
    assert page.shows(handle) == 90.0


def test_the_preset_box_names_the_design_or_what_it_was_modified_from(lab):
    viewer, _ = lab
    viewer.room.propose(PRESETS["figure-eight"], source="api")
    assert viewer.gui.preset.value == "figure-eight" and viewer.gui.reset.disabled
    viewer.room.propose(PRESETS["figure-eight"].replace(wing_span_mm=50.0), source="api")
    assert viewer.gui.preset.value == "modified from figure-eight"
    assert viewer.gui.reset.label == "Reset to figure-eight" and not viewer.gui.reset.disabled
    viewer.load_preset(reset_target(viewer.room.design))
    assert viewer.room.design == PRESETS["figure-eight"]
    assert viewer.gui.preset.options == tuple(PRESETS)


def test_an_older_design_never_rewrites_a_widget_with_a_newer_value_pending(lab):
    viewer, _ = lab
    viewer.room.propose(PROTOTYPE, source="test reset")
    handle = viewer.gui.params["crank_radius_mm"]
    with viewer._apply_lock:                   # as if a browser value arrived, not yet handled
        viewer.guard._arrivals[handle._impl.uuid].append(time.monotonic())
        handle._impl.value = 1.8
    try:
        viewer.room.propose(wing_span_mm=40.0, source="api")    # an older value of it
        assert handle.value == 1.8             # left for its own callback
    finally:
        viewer.guard.started(handle)
        viewer.guard.finished()
    viewer.propose("crank_radius_mm", 1.8)     # its callback
    assert viewer.room.design.crank_radius_mm == 1.8
    assert_screen_is_the_design(viewer)


def test_a_design_that_cannot_turn_names_the_crank_angle_where_it_fails(lab):
    viewer, _ = lab
    err = DesignError("jams", "The mechanism locks there.", "twist_c2_c3_deg")
    err.crank_deg = 137.0
    viewer._refuse("c2-c3 angle 45 deg", err, None, viewer.gui.params["twist_c2_c3_deg"])
    assert "The turn fails at crank angle <b>137°</b>" in viewer.gui.status.content
