"""Review mode in a real browser (Debian Chromium, software WebGL, 1100x700 pages).

A follower's page says "view only, following the presenter", its design sliders are
disabled, and a change it tries is refused: the room's design stays and the page comes back
to it. The presenter's page (opened through the editor link) says it presents and how many
follow, and its change reaches the follower. A share link opened by a follower is a page
that explains.
"""

from __future__ import annotations

import re
from collections.abc import Iterator

import pytest
from browser_helpers import open_lab, press, room_id_of, slider
from web_helpers import EDITOR_TOKEN, Lab, running_lab, wait_for

from app.kinematics import solve
from app.web.review import Refusal

pytestmark = pytest.mark.browser


@pytest.fixture
def review_site() -> Iterator[tuple[Lab, list[Refusal]]]:
    """The whole app in review mode on loopback; yields (lab, refusals)."""
    refusals: list[Refusal] = []
    with running_lab(review=True) as lab:
        lab.app.state.refusal_listeners.append(lambda room_id, r: refusals.append(r))
        yield lab, refusals


def readout(design, samples: int) -> str:
    return f"{solve(design, samples).summary.flap_pp_deg:.2f}°"


def notice(page) -> str:
    """The text of the notice line at the top of the panel (who this browser is)."""
    line = page.locator("p").filter(has_text=re.compile("Presenting|View only")).first
    return line.inner_text() if line.count() else ""


def test_review_labels_disabled_controls_and_the_presenters_change(browser, review_site,
                                                                   dom_id):
    lab, refusals = review_site
    room = lab.rooms.default
    handle = room.face.gui.params["crank_radius_mm"]
    uuid, start, errors = dom_id(handle), room.design, []
    before = readout(start, room.samples)
    room_url = lab.room_url(room)

    editor_context, follower_context = browser.new_context(), browser.new_context()
    try:
        editor = open_lab(editor_context, f"{room_url}?editor={EDITOR_TOKEN}", errors, uuid)
        assert room_id_of(editor) == room.id and EDITOR_TOKEN not in editor.url
        wait_for(lambda: "Presenting" in notice(editor) and "nobody follows" in notice(editor),
                 "the presenter's label")

        follower = open_lab(follower_context, lab.url + "/", errors, uuid)
        assert room_id_of(follower) == room.id              # `/` leads to the presenter
        wait_for(lambda: "View only" in notice(follower), "the follower's label")
        assert "following the presenter" in notice(follower)
        wait_for(lambda: "1 following" in notice(editor), "the presenter's count")

        follower_slider = slider(follower, handle)
        assert follower_slider.get_attribute("aria-disabled") == "true"
        assert slider(editor, handle).get_attribute("aria-disabled") != "true"
        press(follower, follower_slider, "ArrowRight", 2)   # a disabled slider does not move
        assert follower_slider.get_attribute("aria-valuenow") == "1.5"
        assert room.design == start and room.snapshot.generation == 0
        assert follower.get_by_text(before, exact=False).count() > 0

        press(editor, slider(editor, handle), "ArrowRight", 4)
        wait_for(lambda: abs(room.design.crank_radius_mm - 1.7) < 1e-9,
                 "the presenter's 1.7 mm to reach the server")
        after = readout(room.design, room.samples)
        wait_for(lambda: follower_slider.get_attribute("aria-valuenow") == "1.7",
                 "the follower's slider to follow the presenter")
        wait_for(lambda: follower.get_by_text(after, exact=False).count() > 0,
                 f"the follower's readout {after}")
        assert follower_slider.get_attribute("aria-disabled") == "true"   # still disabled

        assert errors == [], errors
        shared = follower.goto(lab.url + "/share?preset=figure-eight")   # a 403 page
        assert shared.status == 403
        assert follower.get_by_text("a review is running", exact=False).count() > 0
        assert len(lab.rooms) == 1 and refusals == []
    finally:
        editor_context.close()
        follower_context.close()
