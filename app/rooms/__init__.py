"""Rooms: each is one design space (design, playback, reference, map, synthesis) that everyone
in it sees; the registry opens, counts and closes them.

    >>> from app.rooms import Room
    >>> room = Room()
    >>> room.propose(crank_radius_mm=2.0).generation
    1
"""

from .ids import made_here, new_room_id, new_token, valid_room_id
from .registry import (
    DEFAULT_IDLE_S,
    DEFAULT_MAX_BROWSERS,
    DEFAULT_MAX_BROWSERS_PER_ROOM,
    DEFAULT_MAX_ROOMS,
    RoomRegistry,
    RoomsBusy,
    RoomsFull,
)
from .room import DEFAULT_SAMPLES, Face, Listener, Room, Snapshot

__all__ = ["DEFAULT_IDLE_S", "DEFAULT_MAX_BROWSERS", "DEFAULT_MAX_BROWSERS_PER_ROOM",
           "DEFAULT_MAX_ROOMS", "DEFAULT_SAMPLES", "Face", "Listener", "Room",
           "RoomRegistry", "RoomsBusy", "RoomsFull", "Snapshot", "made_here", "new_room_id",
           "new_token",
           "valid_room_id"]
