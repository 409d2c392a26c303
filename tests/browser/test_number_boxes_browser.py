"""Every number box shows the design, whatever is typed into it (issue 20 point 4, issue 21
point 4), in a real browser: letters and an empty box are refused naming what was typed (never
a previous refusal) and the box shows the value again; "1,7" is never 17 mm and "2e0" is 2 mm.

Debian Chromium, software WebGL, one page of 1100x800.
"""

from __future__ import annotations

import html

import pytest
from web_helpers import public_lab, wait_for

from app.kinematics import PRESETS, parameter_words
from app.viewer.gui import to_gui

pytestmark = pytest.mark.browser

WAIT_MS = 30_000


@pytest.fixture
def lab_page(chromium):
    with public_lab() as (base, viewer):
        page = chromium.new_page()
        page.set_viewport_size({"width": 1100, "height": 800})
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(f"{base}/r/{viewer.shared.id}/", wait_until="domcontentloaded")
        page.wait_for_selector(f'[id="{viewer.gui.params["crank_radius_mm"]._impl.uuid}"]',
                               state="attached", timeout=WAIT_MS)
        viewer.gui.playing.value = False           # a still page: the test reads its boxes
        yield viewer, page
        page.close()
        assert errors == []


def slider_box(page, handle):
    return page.locator(f'[id="{handle._impl.uuid}"]').locator(
        "xpath=..").locator("input.mantine-NumberInput-input")


def own_box(page, handle):
    return page.locator(f'input[id="{handle._impl.uuid}"]')


def type_into(page, box, text: str, commit: str = "Enter", paste: bool = False) -> None:
    """Select the box's text and type `text` over it (key by key, or at once like a paste),
    then leave it with `commit` (Enter or Tab)."""
    box.click()
    box.press("Control+a")
    if paste:
        page.keyboard.insert_text(text)
    elif text:
        page.keyboard.type(text, delay=20)
    else:
        page.keyboard.press("Backspace")
    box.press(commit)


def shows(box, value: float, digits: int) -> bool:
    text = box.input_value()
    try:
        return abs(float(text) - round(value, digits)) <= 10 ** -digits / 2
    except ValueError:
        return False


def test_letters_in_every_design_box_are_refused_by_name_and_the_box_shows_the_design(
        lab_page):
    viewer, page = lab_page
    for name, handle in viewer.gui.params.items():
        if not hasattr(handle, "precision"):
            continue                                       # a dropdown
        box = slider_box(page, handle)
        box.scroll_into_view_if_needed()
        type_into(page, box, "abc")
        refusal = html.escape(f"Refused: {parameter_words(name)} 'abc'")
        wait_for(lambda r=refusal: r in viewer.gui.status.content, what=f"{name}'s refusal")
        want = to_gui(name, getattr(viewer.shared.design, name))
        wait_for(lambda b=box, w=want, d=handle.precision: shows(b, w, d),
                 what=f"{name}'s box on {want}")
        assert "_mm" not in viewer.gui.status.content and "_deg" not in viewer.gui.status.content
    assert viewer.shared.design == PRESETS["paper-prototype"]          # nothing changed it
    page.get_by_text("Refused: stroke limit 'abc'", exact=False).first.wait_for(
        timeout=WAIT_MS)                                   # the page shows the newest refusal


def test_an_empty_box_is_refused_as_empty_not_as_the_previous_refusal(lab_page):
    viewer, page = lab_page
    handle = viewer.gui.params["crank_radius_mm"]
    box = slider_box(page, handle)
    type_into(page, box, "-5", paste=True)                # an earlier refusal: out of range
    wait_for(lambda: "crank radius -5 mm" in viewer.gui.status.content, what="-5 refused")
    type_into(page, box, "", commit="Tab")
    wait_for(lambda: "left empty" in viewer.gui.status.content, what="the empty box refused")
    assert "-5" not in viewer.gui.status.content
    wait_for(lambda: shows(box, 1.5, handle.precision), what="the box on 1.5")
    assert viewer.shared.design.crank_radius_mm == 1.5


def test_a_comma_is_never_a_thousands_separator_and_2e0_is_2(lab_page):
    viewer, page = lab_page
    handle = viewer.gui.params["crank_radius_mm"]
    box = slider_box(page, handle)
    type_into(page, box, "1,7", paste=True)
    wait_for(lambda: html.escape("crank radius '1,7'") in viewer.gui.status.content,
             what="1,7 refused by name")
    assert "as in 1.7" in viewer.gui.status.content
    wait_for(lambda: shows(box, 1.5, handle.precision), what="the box on 1.5")
    assert viewer.shared.design.crank_radius_mm == 1.5
    type_into(page, box, "1,7")                           # key by key: "1" is sent, then kept
    wait_for(lambda: shows(box, viewer.shared.design.crank_radius_mm, handle.precision),
             what="the box on the design")
    assert viewer.shared.design.crank_radius_mm != 17.0
    type_into(page, box, "2e0", paste=True)
    wait_for(lambda: viewer.shared.design.crank_radius_mm == 2.0, what="2e0 read as 2 mm")
    wait_for(lambda: shows(box, 2.0, handle.precision), what="the box on 2")


def test_the_map_and_analysis_boxes_refuse_letters_and_show_their_value(lab_page):
    viewer, page = lab_page
    m, s = viewer.gui.map, viewer.gui.synthesis
    for tab, handles in (("Map", [m.x.low, m.x.high, m.x.cells, m.y.low, m.y.high,
                                  m.y.cells]),
                         ("Analysis", [s.target, s.hinge])):
        page.get_by_role("tab", name=tab).click()
        for handle in handles:
            box = own_box(page, handle)
            box.wait_for(timeout=WAIT_MS)
            before = handle.value
            type_into(page, box, "x1", paste=True)
            page.get_by_text(f"'x1' is not a number: the {handle.label} box", exact=False
                             ).first.wait_for(timeout=WAIT_MS)
            wait_for(lambda b=box, w=before: shows(b, w, 6),
                     what=f"{handle.label} back on {before}")
            assert handle.value == before
    page.get_by_role("tab", name="Analysis").click()
    type_into(page, own_box(page, s.target), "3e1", paste=True)
    wait_for(lambda: s.target.value == 30.0, what="3e1 read as 30")
