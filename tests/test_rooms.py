"""Rooms: a room's design (serialised recompute, generations, listeners, rejections keep the
last), its editing rights, and the registry's limits, idle expiry and reclaim."""

from __future__ import annotations

import threading

import pytest
from hypothesis import given
from hypothesis import strategies as st

from app.kinematics import PRESETS, DesignError
from app.rooms import (
    Room,
    RoomRegistry,
    RoomsBusy,
    RoomsFull,
    new_room_id,
    new_token,
    valid_room_id,
)

PROTOTYPE = PRESETS["paper-prototype"]


# ---------------------------------------------------------------- one room's design


def test_accepted_changes_are_numbered_and_told_in_order():
    room, seen = Room(), []
    room.subscribe(lambda snap: seen.append((snap.generation, snap.design.crank_radius_mm)))
    room.propose(crank_radius_mm=2.0, source="test")
    room.propose(PRESETS["paper-14-deg"])
    assert seen == [(1, 2.0), (2, 1.5)]
    assert room.snapshot.cycle.design == room.design == PRESETS["paper-14-deg"]


def test_a_rejection_changes_nothing():
    room, seen = Room(), []
    room.subscribe(seen.append)
    before = room.snapshot
    with pytest.raises(DesignError):
        room.propose(hinge_angle_deg=5.0)
    snap, err = room.try_propose(stroke_limit_mm=0.5)
    assert err is not None and err.reason == "stroke-exceeded"
    assert snap is before and room.snapshot is before and seen == []


def test_the_same_design_is_not_a_new_generation():
    room = Room()
    assert room.propose(PROTOTYPE).generation == 0


def test_unsubscribed_listeners_are_not_told():
    room, seen = Room(), []
    room.subscribe(seen.append)
    room.unsubscribe(seen.append)
    room.unsubscribe(seen.append)
    room.propose(crank_radius_mm=2.0)
    assert seen == []


def test_concurrent_proposals_are_serialised():
    room, seen = Room(), []
    room.subscribe(lambda snap: seen.append(snap.generation))
    radii = [1.0 + 0.05 * i for i in range(16)]
    threads = [threading.Thread(target=room.propose, kwargs={"crank_radius_mm": r})
               for r in radii]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=30)
    assert seen == sorted(seen) and len(seen) == len(set(seen))
    assert room.snapshot.generation == seen[-1]
    assert room.snapshot.cycle.design == room.design


# ---------------------------------------------------------------- ids and rights


def test_room_ids_are_long_random_and_valid():
    ids = {new_room_id() for _ in range(200)}
    assert len(ids) == 200 and all(valid_room_id(i) and len(i) >= 16 for i in ids)


@pytest.mark.parametrize("text", ["", "short", "x" * 41, "abc/defgh", "abcdefg h", "ä" * 10,
                                  "../../etc", "abcdefgh?x=1"])
def test_invalid_room_ids(text):
    assert not valid_room_id(text)


def test_an_open_room_lets_everyone_edit():
    room = Room()
    assert not room.review and room.is_editor(()) and room.is_editor((None, "anything"))


@given(guess=st.text(max_size=40) | st.none())
def test_a_review_room_lets_only_its_token_edit(guess):
    token = new_token()
    room = Room(editor_token=token)
    assert room.review and len(token) >= 32
    assert room.is_editor((guess, token)) and room.is_editor((token,))
    assert room.is_editor((guess,)) == (guess == token)


# ---------------------------------------------------------------- the registry


class FakeClock:
    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


class FakeFace:
    """Records that it was stopped (a viewer without viser)."""

    def __init__(self, room: Room):
        self.room, self.stopped = room, False
        self.address, self.notice_id = "/nonexistent", "notice"

    def stop(self) -> None:
        self.stopped = True

    def gui_state(self, uuid):
        return None

    def control_ids(self):
        return frozenset()

    def personal_ids(self):
        return frozenset()


@pytest.fixture
def clock() -> FakeClock:
    return FakeClock()


@pytest.fixture
def faces() -> list[FakeFace]:
    return []


@pytest.fixture
def rooms(clock, faces) -> RoomRegistry:
    def open_face(room):
        faces.append(FakeFace(room))
        return faces[-1]

    return RoomRegistry(PROTOTYPE, open_face, max_rooms=3, idle_s=60.0, clock=clock)


def test_a_browser_opens_a_room_on_the_start_design_and_a_second_joins_it(rooms, faces):
    room_id = new_room_id()
    room, created, reopened = rooms.join(room_id)
    assert created and not reopened and room.id == room_id and room.design == PROTOTYPE
    assert faces[0].room is room and room.face is faces[0]
    again, created, _ = rooms.join(room_id)
    assert again is room and not created and rooms.browsers(room) == 2 and len(faces) == 1


def test_join_existing_never_opens_a_room(rooms):
    assert rooms.join_existing(new_room_id()) is None and len(rooms) == 0


def test_rooms_are_separate(rooms):
    first, _, _ = rooms.join(new_room_id())
    second, _, _ = rooms.join(new_room_id())
    first.propose(crank_radius_mm=2.0)
    assert second.design == PROTOTYPE and second.snapshot.generation == 0


def test_an_empty_room_closes_after_the_idle_time_and_not_before(rooms, clock, faces):
    room, _, _ = rooms.join(new_room_id())
    clock.now += 3600
    assert rooms.expire() == []                 # a browser is in it: never idle
    rooms.leave(room)
    clock.now += 59.0
    assert rooms.expire() == [] and room.id in rooms
    clock.now += 1.0
    assert rooms.expire() == [room.id]
    assert room.id not in rooms and faces[0].stopped and room.face is None
    assert rooms.was_closed(room.id)


def test_a_room_made_for_nobody_expires_too(rooms, clock):
    room = rooms.create(PRESETS["figure-eight"])
    clock.now += 61.0
    assert rooms.expire() == [room.id]


def test_coming_back_to_a_closed_room_opens_a_new_one_and_says_so(rooms, clock):
    room, _, _ = rooms.join(new_room_id())
    room.propose(crank_radius_mm=2.0)
    rooms.leave(room)
    clock.now += 61.0
    rooms.expire()
    again, created, reopened = rooms.join(room.id)
    assert created and reopened and again is not room and again.design == PROTOTYPE


def test_the_default_room_is_pinned(rooms, clock):
    default = rooms.default
    assert rooms.default is default and default.id in rooms
    clock.now += 10_000
    assert rooms.expire() == []
    for _ in range(2):
        rooms.create()
    rooms.create()                               # at the limit: reclaims, never the default
    assert default.id in rooms and len(rooms) == 3


def test_past_the_limit_the_longest_idle_empty_room_is_reclaimed(rooms, clock, faces):
    a = rooms.create()
    clock.now += 1
    b = rooms.create()
    clock.now += 1
    c, _, _ = rooms.join(new_room_id())          # has a browser
    a_browser = rooms.join(a.id)[0]
    rooms.leave(a_browser)                       # a: idle since now, b: idle longer
    clock.now += 1
    d = rooms.create()
    assert b.id not in rooms and all(r.id in rooms for r in (a, c, d))
    assert faces[1].room is b and faces[1].stopped


def test_when_every_room_has_browsers_the_lab_is_full_and_nothing_changes(rooms):
    held = [rooms.join(new_room_id())[0] for _ in range(3)]
    assert not rooms.has_room_for() and rooms.has_room_for(held[0].id)
    with pytest.raises(RoomsFull) as info:
        rooms.join(new_room_id())
    assert "3 rooms" in str(info.value) and len(rooms) == 3
    with pytest.raises(RoomsFull):
        rooms.create()
    rooms.leave(held[1])
    assert rooms.has_room_for()
    rooms.create()
    assert held[1].id not in rooms


def test_many_browsers_arriving_at_once_open_one_room(rooms, faces):
    room_id, got = new_room_id(), []
    threads = [threading.Thread(target=lambda: got.append(rooms.join(room_id)[0]))
               for _ in range(12)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=30)
    assert len({id(r) for r in got}) == 1 and len(faces) == 1
    assert rooms.browsers(got[0]) == 12


def test_close_all_stops_every_face(rooms, faces):
    rooms.open_default()
    rooms.join(new_room_id())
    rooms.close_all()
    assert len(rooms) == 0 and all(f.stopped for f in faces)


def test_a_failing_face_stop_does_not_stop_the_registry(rooms, faces, clock):
    room = rooms.create()
    faces[-1].stop = lambda: 1 / 0
    clock.now += 61
    assert rooms.expire() == [room.id] and room.id not in rooms


def test_a_room_id_cannot_be_opened_twice(rooms):
    room = rooms.create()
    with pytest.raises(ValueError):
        rooms.create(room_id=room.id)


def test_opening_waits_its_turn_and_gives_up_with_busy(clock, monkeypatch):
    import app.rooms.registry as registry

    gate, started = threading.Event(), threading.Event()

    def slow_face(room):
        started.set()
        gate.wait(10)
        return FakeFace(room)

    monkeypatch.setattr(registry, "CREATE_WAIT_S", 0.2)
    rooms = RoomRegistry(PROTOTYPE, slow_face, clock=clock)
    builder = threading.Thread(target=rooms.create)
    builder.start()
    started.wait(10)
    with pytest.raises(RoomsBusy):
        rooms.create()
    gate.set()
    builder.join(10)
    assert len(rooms) == 1
