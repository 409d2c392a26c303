"""Compatibility name: the shared design is now a room (`app.rooms.Room`).

Code written against `SharedDesign` keeps working (a `Room` has the same interface:
`snapshot`, `design`, `propose`, `try_propose`, `subscribe`, `unsubscribe`); new code imports
`app.rooms`.
"""

from .rooms.room import DEFAULT_SAMPLES, Listener, Snapshot
from .rooms.room import Room as SharedDesign

__all__ = ["DEFAULT_SAMPLES", "Listener", "SharedDesign", "Snapshot"]
