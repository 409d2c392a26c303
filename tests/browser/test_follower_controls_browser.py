"""A follower of a review, in a real browser: the room's number boxes are disabled like
their sliders, and the follower's own view controls (this browser's) work."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from browser_helpers import open_lab
from web_helpers import Lab, running_lab, wait_for

pytestmark = pytest.mark.browser


@pytest.fixture
def review_lab() -> Iterator[tuple[Lab, list]]:
    refusals: list = []
    with running_lab(review=True) as lab:
        lab.app.state.refusal_listeners.append(lambda room_id, r: refusals.append(r))
        yield lab, refusals


def test_a_followers_number_boxes_are_disabled_and_its_view_controls_work(browser,
                                                                          review_lab):
    lab, refusals = review_lab
    room, errors = lab.rooms.default, []
    context = browser.new_context()
    try:
        page = open_lab(context, lab.room_url(room), errors)
        wait_for(lambda: page.locator('[role="slider"][aria-disabled="true"]').count() > 0,
                 "the disabled sliders")
        boxes = page.evaluate("""() => [...document.querySelectorAll('[role=slider]')].map(
            s => s.closest('.mantine-Slider-root')).filter(Boolean).map(root =>
            root.parentElement.querySelector('input:not([type=hidden])')).filter(Boolean)
            .map(i => i.disabled)""")
        assert len(boxes) > 5 and all(boxes), boxes
        axes = page.get_by_text("Show joint axes", exact=True)
        box = axes.locator("xpath=ancestor::div[.//input[@type='checkbox']][1]"
                           "//input[@type='checkbox']").first
        assert not box.is_disabled()
        before = box.is_checked()
        box.click()
        wait_for(lambda: box.is_checked() != before, "the follower's own checkbox")
        page.wait_for_timeout(1000)
        assert box.is_checked() != before and refusals == []     # not snapped back
        assert errors == [], errors
    finally:
        context.close()
