"""Rooms: the newest value wins (issue 15 item 1). Offers of a key replace each other while
they wait; the room's worker solves them in order of arrival and tells the listeners the
newest snapshot, outside the lock; API proposals keep their meaning."""

from __future__ import annotations

import threading

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from app.kinematics import PRESETS, DesignError, solve
from app.rooms import Room

PROTOTYPE = PRESETS["paper-prototype"]
WAIT_S = 10.0
KEY = ("widget", "crank_radius_mm")


class BlockedListener:
    """A listener that holds the drawing thread until released (a slow draw)."""

    def __init__(self, room: Room):
        self.seen: list[int] = []
        self.entered = threading.Event()
        self.release = threading.Event()
        self.lock_free: list[bool] = []
        self._room = room
        room.subscribe(self)

    def __call__(self, snap) -> None:
        self.seen.append(snap.generation)
        probe: list[bool] = []

        def try_lock() -> None:        # from another thread: is the room's lock free?
            probe.append(self._room._lock.acquire(timeout=2))
            if probe[0]:
                self._room._lock.release()

        t = threading.Thread(target=try_lock)
        t.start()
        t.join()
        self.lock_free.append(probe[0])
        self.entered.set()
        self.release.wait(WAIT_S)


def test_a_drag_never_builds_a_queue_and_ends_on_its_last_value():
    room = Room(PROTOTYPE)
    listener = BlockedListener(room)
    room.offer(KEY, {"crank_radius_mm": 1.6})
    assert listener.entered.wait(WAIT_S)                 # drawing 1.6; the hand moves on
    values = [round(1.6 + 0.05 * i, 2) for i in range(1, 30)]
    for value in values:
        room.offer(KEY, {"crank_radius_mm": value})
    assert room.waiting(KEY)
    listener.release.set()
    assert room.wait_idle(WAIT_S)
    assert room.design.crank_radius_mm == values[-1]
    assert listener.seen == [1, 2]                       # 1.6, then only the newest
    assert all(listener.lock_free), "listeners must be told outside the room's lock"
    assert not room.waiting(KEY)


def test_an_api_proposal_comes_after_the_offers_that_arrived_before_it():
    room = Room(PROTOTYPE)
    listener = BlockedListener(room)
    room.offer(("widget", "wing_span_mm"), {"wing_span_mm": 40.0})
    assert listener.entered.wait(WAIT_S)
    room.offer(KEY, {"crank_radius_mm": 2.0})            # waits while 40 mm is drawn
    snap = room.propose(crank_radius_mm=1.7, source="api")   # answers without drawing
    assert snap.design.crank_radius_mm == 1.7 and snap.design.wing_span_mm == 40.0
    assert room.design == snap.design                    # the older offer did not win
    listener.release.set()
    assert room.wait_idle(WAIT_S)
    assert room.design.crank_radius_mm == 1.7 and listener.seen[-1] == snap.generation


def test_a_rejected_offer_is_told_and_changes_nothing():
    room, told = Room(PROTOTYPE.replace(twist_c1_c2_deg=45.0)), []
    before = room.snapshot
    room.offer(("widget", "twist_c2_c3_deg"), {"twist_c2_c3_deg": 45.0},
               done=lambda snap, err: told.append((snap, err)))
    assert room.wait_idle(WAIT_S)
    (snap, err), = told
    assert isinstance(err, DesignError) and snap is before and room.snapshot is before


def test_a_replaced_offer_is_never_told():
    room = Room(PROTOTYPE)
    listener = BlockedListener(room)
    told: list[float] = []
    room.offer(("widget", "wing_span_mm"), {"wing_span_mm": 40.0})
    assert listener.entered.wait(WAIT_S)
    for value in (1.6, 1.7, 1.8):
        room.offer(KEY, {"crank_radius_mm": value},
                   done=lambda snap, err, v=value: told.append(v))
    listener.release.set()
    assert room.wait_idle(WAIT_S)
    assert told == [1.8]


def test_waiting_names_a_newer_accepted_value_until_it_is_told():
    room = Room(PROTOTYPE)
    listener = BlockedListener(room)
    room.offer(("widget", "wing_span_mm"), {"wing_span_mm": 40.0})
    assert listener.entered.wait(WAIT_S)                  # generation 1 being drawn
    room.propose(crank_radius_mm=1.9)                     # generation 2, not yet told
    assert room.snapshot.generation == 2
    assert room.waiting(("api",), generation=1) is False  # a key nobody offered
    room.offer(KEY, {"crank_radius_mm": 2.1})
    assert room.waiting(KEY, generation=1)
    listener.release.set()
    assert room.wait_idle(WAIT_S)
    assert not room.waiting(KEY) and room.design.crank_radius_mm == 2.1


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["crank_radius_mm", "wing_span_mm",
                                            "wing_chord_mm"]),
                          st.integers(0, 20)), min_size=1, max_size=25))
def test_the_last_value_offered_per_widget_is_the_design(offers):
    room = Room(PROTOTYPE)
    ranges = {"crank_radius_mm": (1.0, 0.05), "wing_span_mm": (30.0, 1.0),
              "wing_chord_mm": (15.0, 1.0)}
    last = {}
    for name, step in offers:
        low, per = ranges[name]
        value = round(low + per * step, 4)
        last[name] = value
        room.offer(("widget", name), {name: value})
    assert room.wait_idle(WAIT_S)
    assert {n: getattr(room.design, n) for n in last} == last


def test_a_mass_or_aero_change_keeps_the_solved_motion():
    room = Room(PROTOTYPE)
    motion = room.snapshot.cycle
    snap = room.propose(wing_pitch_deg=12.0, vehicle_mass_g=1.0, part_density_g_cm3=2.0)
    assert snap.cycle.flap_deg is motion.flap_deg and snap.cycle.design == snap.design
    fresh = solve(snap.design, room.samples)
    assert snap.cycle.summary == fresh.summary and snap.cycle.warnings == fresh.warnings
    assert np.allclose(snap.cycle.wing_tip_mm, fresh.wing_tip_mm)
    moved = room.propose(crank_radius_mm=1.8)
    assert moved.cycle.flap_deg is not motion.flap_deg
