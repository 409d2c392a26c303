"""The Forces tab in a real browser (Debian Chromium, software WebGL).

What a person sees: the tab shows the lift-to-weight, what hover would take and the motor's
numbers; moving a slider in the page changes them to what `solve_forces` gives; the force
arrows appear in the 3D view when ticked. Set FLAPLAB_SCREENSHOTS to a directory to keep
screenshots of the tab (before and after the slider).
"""

from __future__ import annotations

import pytest
from browser_helpers import keep_screenshot
from web_helpers import wait_for

from app.forces import solve_forces
from app.forces.synthesis import synthesize_lift

pytestmark = pytest.mark.browser

def _shot(page, name: str) -> None:
    keep_screenshot(page, f"forces-{name}.png")


def _text_shown(page, text: str) -> bool:
    return page.get_by_text(text, exact=False).count() > 0


def test_forces_tab_shows_numbers_that_follow_a_slider(viewer, open_page, page_errors,
                                                       dom_id):
    page = open_page()
    page.set_viewport_size({"width": 1400, "height": 900})
    page.get_by_role("tab", name="Forces").click()
    f = solve_forces(viewer.room.design, viewer.room.samples)
    hover = synthesize_lift(viewer.room.design, 1.0, "crank_hz")
    lift = f"Lift {f.summary.lift_to_weight:.2g} of its 1.6 g"
    wait_for(lambda: _text_shown(page, lift), what=lift)
    wait_for(lambda: _text_shown(page, f"{hover.value:.0f} Hz"), what="the hover frequency")
    torque = f"{f.summary.motor_torque_peak_mn_m:.3g} mN·m"
    wait_for(lambda: _text_shown(page, torque), what=torque)
    assert _text_shown(page, f"{f.summary.stroke_arc_chords:.2f} chords")
    viewer.gui.forces.show_arrows.value = True        # as a click would, for every page
    page.wait_for_timeout(1500)                        # a few software-rendered frames
    _shot(page, "before")

    handle = viewer.gui.params["wing_chord_mm"]
    slider = page.locator(f'[id="{dom_id(handle)}"] [role="slider"]')
    slider.scroll_into_view_if_needed()
    slider.focus()
    for _ in range(4):               # 4 steps of 1 mm; >50 ms apart (browser throttle)
        page.keyboard.press("ArrowRight")
        page.wait_for_timeout(120)
    wait_for(lambda: viewer.room.design.wing_chord_mm == 24.0,
             what="the server to receive a 24 mm chord")
    after = solve_forces(viewer.room.design, viewer.room.samples)
    assert after.summary.lift_to_weight > 1.15 * f.summary.lift_to_weight
    new_lift = f"Lift {after.summary.lift_to_weight:.2g} of its 1.6 g"
    wait_for(lambda: _text_shown(page, new_lift), what=new_lift)
    new_torque = f"{after.summary.motor_torque_peak_mn_m:.3g} mN·m"
    wait_for(lambda: _text_shown(page, new_torque), what=new_torque)
    assert not _text_shown(page, lift)
    hz = synthesize_lift(viewer.room.design, 1.0, "crank_hz").value
    wait_for(lambda: _text_shown(page, f"{hz:.0f} Hz"), what="the new hover frequency")
    page.get_by_text("Lift and drag of one wing").first.scroll_into_view_if_needed()
    page.wait_for_timeout(1000)
    _shot(page, "after")
    assert page_errors == []
