"""Helpers for tests that share one viewer between several tests."""

from __future__ import annotations

from app.kinematics import PRESETS


def reset_viewer(v, design=None):
    """Put a module-scoped viewer back as a fresh one shows it: the prototype (or `design`),
    playing, no reference, no force arrows, every panel idle."""
    v.room.propose(design or PRESETS["paper-prototype"], source="test reset", require=False)
    assert v.room.wait_idle(10.0)
    v.gui.playing.value = True
    v.clear_reference()
    v.gui.forces.show_arrows.value = False
    assert v.wait_idle(30.0)
    return v
