"""The shared design: serialised recompute, generations, listeners, rejections keep the last."""

from __future__ import annotations

import threading

import pytest

from app.kinematics import PRESETS, DesignError
from app.state import SharedDesign


def test_accepted_changes_are_numbered_and_told_in_order():
    shared, seen = SharedDesign(), []
    shared.subscribe(lambda snap: seen.append((snap.generation, snap.design.crank_radius_mm)))
    shared.propose(crank_radius_mm=2.0, source="test")
    shared.propose(PRESETS["paper-14-deg"])
    assert seen == [(1, 2.0), (2, 1.5)]
    assert shared.snapshot.cycle.design == shared.design == PRESETS["paper-14-deg"]


def test_a_rejection_changes_nothing():
    shared, seen = SharedDesign(), []
    shared.subscribe(seen.append)
    before = shared.snapshot
    with pytest.raises(DesignError):
        shared.propose(hinge_angle_deg=5.0)
    snap, err = shared.try_propose(stroke_limit_mm=0.5)
    assert err is not None and err.reason == "stroke-exceeded"
    assert snap is before and shared.snapshot is before and seen == []


def test_the_same_design_is_not_a_new_generation():
    shared = SharedDesign()
    assert shared.propose(PRESETS["paper-prototype"]).generation == 0


def test_unsubscribed_listeners_are_not_told():
    shared, seen = SharedDesign(), []
    shared.subscribe(seen.append)
    shared.unsubscribe(seen.append)
    shared.unsubscribe(seen.append)
    shared.propose(crank_radius_mm=2.0)
    assert seen == []


def test_concurrent_proposals_are_serialised():
    shared, seen = SharedDesign(), []
    shared.subscribe(lambda snap: seen.append(snap.generation))
    radii = [1.0 + 0.05 * i for i in range(16)]
    threads = [threading.Thread(target=shared.propose, kwargs={"crank_radius_mm": r})
               for r in radii]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=30)
    assert seen == sorted(seen) and len(seen) == len(set(seen))
    assert shared.snapshot.generation == seen[-1]
    assert shared.snapshot.cycle.design == shared.design
