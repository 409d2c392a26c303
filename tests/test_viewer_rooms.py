"""A room's viewer: its lifecycle (no work without browsers, stopping lets go of the room and
its socket), its two links, and which controls a read-only browser gets disabled."""

from __future__ import annotations

import logging
import os
import time
from concurrent.futures import ThreadPoolExecutor

import pytest
from web_helpers import SocketBrowser, visiting, wait_for

from app.kinematics import PRESETS
from app.rooms import Room
from app.viewer import start_viewer

INVITE = "http://127.0.0.1:8000/r/abcdefghijklmnop/"


@pytest.fixture
def viewer():
    v = start_viewer(Room(), public_url="http://127.0.0.1:8000/", invite_link=INVITE,
                     draw_unwatched=True)
    assert v.wait_idle(30.0)
    try:
        yield v
    finally:
        v.stop()


def test_without_browsers_the_animation_does_no_work(viewer):
    assert viewer.gui.playing.value
    start = viewer._phase
    time.sleep(0.4)                                   # 12 frames at 30 fps, if it worked
    assert viewer._phase == start and not viewer.server.get_clients()


@pytest.mark.slow
def test_a_browser_starts_the_animation_and_leaving_stops_it(viewer):
    start = viewer._phase
    with visiting(viewer):
        wait_for(lambda: viewer._phase != start, "the animation to run")
    wait_for(lambda: not viewer.server.get_clients(), "the browser to leave")
    time.sleep(0.1)                                   # a frame already drawing may finish
    stopped = viewer._phase
    time.sleep(0.3)                                   # the quiet window: 9 frames, if it ran
    assert viewer._phase == stopped


def test_stop_lets_go_of_the_room_and_removes_the_socket():
    room = Room()
    v = start_viewer(room, draw_unwatched=True)
    assert v.wait_idle(30.0)
    v.stop()
    assert not os.path.exists(v.address) and not v._thread.is_alive()
    room.propose(crank_radius_mm=2.0)                 # a stopped viewer is not told
    assert v.generation == 0


def test_the_two_links_are_the_room_and_a_copy_of_its_design(viewer):
    share = viewer.gui.share
    assert share.invite.label == "Invite to this room" and share.invite.value == INVITE
    assert share.link.label == "Share this design (a copy)"
    assert share.link.value.startswith("http://127.0.0.1:8000/share?preset=paper-prototype")
    share.invite.value = "edited"
    assert share.invite.value == INVITE               # put back
    viewer.room.propose(PRESETS["figure-eight"])
    assert share.invite.value == INVITE and "figure-eight" in share.link.value


def test_read_only_browsers_get_every_control_disabled_but_links_and_downloads(viewer):
    g = viewer.gui
    controls, personal = viewer.control_ids(), viewer.personal_ids()
    for handle in (*g.params.values(), g.preset, g.reset, g.playing, g.slowdown,
                   g.compare.pin, g.synthesis.apply, g.map.compute):
        assert handle._impl.uuid in controls
    for handle in (g.share.link, g.share.invite, *g.share.downloads.values()):
        assert handle._impl.uuid not in controls
    assert personal == {b._impl.uuid for b in g.share.downloads.values()}
    assert viewer.notice_id == g.notice._impl.uuid and viewer.notice_id not in controls


def test_pages_opening_at_once_each_get_their_own_view_controls(caplog):
    """viser's View folder is a context one thread may hold at a time: 24 pages opening at
    once (each in a thread of viser's pool) all get their controls, and nothing raises."""
    v = start_viewer(Room(), draw_unwatched=True)
    try:
        with caplog.at_level(logging.ERROR), ThreadPoolExecutor(24) as pool:
            pages = list(pool.map(lambda _: SocketBrowser(v.address), range(24)))
            try:
                wait_for(lambda: len(v.views) == 24, what="every page's view controls")
            finally:
                for page in pages:
                    page.close()
        assert not [r for r in caplog.records if "already active" in r.getMessage()
                    or r.exc_info], [r.getMessage() for r in caplog.records]
    finally:
        v.stop()
