"""Playback that does not die quietly (issue 21 item 3): viser's events are set on viser's own
loop thread, the animation starts again (logged, with the room's id) after an error, and the
log lines carry a time."""

from __future__ import annotations

import logging
import threading
import time

from web_helpers import SocketBrowser, wait_for

from app.viewer.loopsafe import LoopSafeEvent, loop_of


def test_a_set_from_another_thread_runs_on_the_loop_thread(viewer, monkeypatch):
    loop, loop_thread = loop_of(viewer.server)
    ran_in: list[int] = []
    real = LoopSafeEvent._set_on_loop

    def recorded(self):
        ran_in.append(threading.get_ident())
        real(self)

    monkeypatch.setattr(LoopSafeEvent, "_set_on_loop", recorded)
    event = viewer.server._websock_server._broadcast_buffer.message_event
    assert isinstance(event, LoopSafeEvent)
    loop.call_soon_threadsafe(event.clear)
    wait_for(lambda: not event.is_set(), what="the event cleared on the loop")
    worker = threading.Thread(target=event.set)
    worker.start()
    worker.join()
    wait_for(lambda: event.is_set(), what="the event set")
    assert ran_in == [loop_thread] and loop_thread != threading.get_ident()


def test_the_animation_starts_again_after_an_error_and_says_so(viewer, caplog, monkeypatch):
    import app.viewer.playback as playback

    monkeypatch.setattr(playback, "RESTART_S", 0.05)
    failed = []
    real = viewer.scene.show_sample

    def once(*args, **kwargs):
        if not failed:
            failed.append(True)
            raise RuntimeError("deque mutated during iteration")
        return real(*args, **kwargs)

    viewer.scene.show_sample = once
    with caplog.at_level(logging.ERROR, logger="app.viewer.playback"), \
            SocketBrowser(viewer.address):                # a page: the animation plays
        wait_for(lambda: failed, what="the animation to fail once")
        phase = viewer._phase
        time.sleep(0.3)
        assert viewer._phase != phase, "the animation did not start again"
        assert viewer._thread.is_alive()
    (record,) = [r for r in caplog.records if "starts again" in r.getMessage()]
    assert viewer.room.id in record.getMessage() and record.exc_info is not None


def test_flaplab_log_lines_have_a_time_and_a_room(capsys):
    from app.server import configure_logging

    log = logging.getLogger("app")
    before = list(log.handlers)
    try:
        for handler in before:
            log.removeHandler(handler)
        configure_logging()
        logging.getLogger("app.rooms.room").error("room %s: a test line", "ROOM1234")
        line = capsys.readouterr().err.strip().splitlines()[-1]
        assert time.strftime("%Y-") in line and "ROOM1234" in line and "ERROR" in line
    finally:
        for handler in list(log.handlers):
            log.removeHandler(handler)
        for handler in before:
            log.addHandler(handler)
        log.propagate = True


def test_a_frame_waits_while_a_page_has_not_taken_the_last_one(viewer):
    """Frames no faster than each page takes them (issue 21 item 2): the animation skips a
    frame while some page's cursor in viser's broadcast buffer is behind the last frame."""
    buffer = viewer.server._websock_server._broadcast_buffer
    with SocketBrowser(viewer.address):
        wait_for(lambda: viewer.server.get_clients(), what="the page")
        wait_for(lambda: buffer.generator_cursors, what="the page's cursor")
        viewer._frame_mark = buffer.message_counter - 1
        wait_for(lambda: not viewer._pages_behind(), what="the page to take everything")
        viewer._frame_mark = buffer.message_counter + 10     # a frame it has not taken yet
        assert viewer._pages_behind()
