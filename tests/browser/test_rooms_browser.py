"""Rooms in a real browser (Debian Chromium, software WebGL, 1100x700 pages), with separate
browser contexts as separate people: each gets a lab of its own, an invite link puts two in
one room, a share link gives a third a copy and leaves the original room alone.
"""

from __future__ import annotations

from urllib.parse import urlsplit

import pytest
from browser_helpers import link_field, open_lab, press, room_id_of, slider
from web_helpers import wait_for

from app.kinematics import PRESETS

pytestmark = pytest.mark.browser
PROTOTYPE = PRESETS["paper-prototype"]
INVITE, SHARE = "Invite to this room", "Share this design (a copy)"


def viewer_of(lab, page):
    """The viewer of the room a page shows."""
    return lab.rooms.get(room_id_of(page)).face


def value_of(page, handle) -> float:
    return float(slider(page, handle).get_attribute("aria-valuenow"))


def test_each_browser_gets_a_room_of_its_own(lab, new_context):
    errors: list[str] = []
    first = open_lab(new_context(), lab.url + "/", errors)
    second = open_lab(new_context(), lab.url + "/", errors)
    assert room_id_of(first) != room_id_of(second)
    mine, theirs = viewer_of(lab, first), viewer_of(lab, second)
    radius = mine.gui.params["crank_radius_mm"]
    press(first, slider(first, radius), "ArrowRight", 4)
    wait_for(lambda: abs(mine.room.design.crank_radius_mm - 1.7) < 1e-9,
             "the first room to get 1.7 mm")
    second.wait_for_timeout(1000)
    assert theirs.room.design == PROTOTYPE and theirs.room.snapshot.generation == 0
    assert value_of(second, theirs.gui.params["crank_radius_mm"]) == 1.5
    assert errors == [], errors


def test_an_invite_link_puts_two_pages_in_one_room(lab, new_context):
    errors: list[str] = []
    host = open_lab(new_context(), lab.url + "/", errors)
    viewer = viewer_of(lab, host)
    invite = link_field(host, INVITE)
    assert invite == lab.room_url(viewer.room)
    guest = open_lab(new_context(), invite, errors)
    assert room_id_of(guest) == viewer.room.id and len(lab.rooms) == 2  # + the default
    radius = viewer.gui.params["crank_radius_mm"]
    press(guest, slider(guest, radius), "ArrowLeft", 2)
    wait_for(lambda: abs(viewer.room.design.crank_radius_mm - 1.4) < 1e-9,
             "the guest's 1.4 mm to reach the room")
    wait_for(lambda: value_of(host, radius) == 1.4, "the host's slider to follow the guest")
    assert errors == [], errors


def test_a_share_link_gives_a_copy_and_leaves_the_room_unchanged(lab, new_context):
    errors: list[str] = []
    owner = open_lab(new_context(), lab.url + "/", errors)
    original = viewer_of(lab, owner)
    design = PRESETS["figure-eight"].replace(wing_span_mm=50.0, crank_radius_mm=2.0)
    original.room.propose(design)
    generation = original.room.snapshot.generation
    wait_for(lambda: link_field(owner, SHARE).endswith(
        "/share?preset=figure-eight&crank_radius_mm=2.0&wing_span_mm=50.0"), "the share link")
    link = link_field(owner, SHARE)
    assert urlsplit(link).netloc == urlsplit(lab.url).netloc

    sockets: list[str] = []
    reader_context = new_context()
    reader_context.on("page", lambda p: p.on("websocket", lambda ws: sockets.append(ws.url)))
    reader = open_lab(reader_context, link, errors)
    copy = viewer_of(lab, reader)
    assert copy is not original and copy.room.design == design
    params = copy.gui.params
    wait_for(lambda: value_of(reader, params["wing_span_mm"]) == 50.0, "the copy's wing span")
    assert value_of(reader, params["crank_radius_mm"]) == 2.0
    assert value_of(reader, params["hinge_offset_mm"]) == 2.0     # the preset's
    assert sockets and all(urlsplit(u).path == f"/r/{copy.room.id}" for u in sockets)

    press(reader, slider(reader, params["crank_radius_mm"]), "ArrowRight", 2)
    wait_for(lambda: copy.room.snapshot.generation > 1, "the copy to change")
    assert original.room.design == design
    assert original.room.snapshot.generation == generation
    assert errors == [], errors
