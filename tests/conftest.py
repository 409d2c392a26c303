"""Shared test settings (hypothesis runs the same examples every time), API and viewer
fixtures."""

import pytest
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, settings

from app.kinematics import PRESETS
from app.rooms import Room, RoomRegistry
from app.viewer import start_viewer
from app.web import create_app

settings.register_profile(
    "default", max_examples=60, deadline=None, derandomize=True,
    suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("default")

#: The test client's base URL: an allowed host (TestClient's own "testserver" is not one).
BASE_URL = "http://127.0.0.1"


@pytest.fixture
def shared() -> Room:
    """A fresh default room on the paper prototype."""
    return Room(PRESETS["paper-prototype"])


@pytest.fixture
def rooms() -> RoomRegistry:
    """Rooms without viewers, at most 4 (the default room included)."""
    return RoomRegistry(PRESETS["paper-prototype"], max_rooms=4)


@pytest.fixture
def lab_client(rooms):
    """The web app over `rooms` (its default room opened), without viewers."""
    with TestClient(create_app(rooms), base_url=BASE_URL) as c:
        yield c


@pytest.fixture
def viewer():
    """A viewer of a fresh paper-prototype room (its viser server on a private socket)."""
    v = start_viewer(Room(), draw_unwatched=True)
    assert v.wait_idle(30.0)    # every panel is shown: let their first background work finish
    try:
        yield v
    finally:
        v.stop()


@pytest.fixture
def client(shared):
    """The web app whose default room is `shared`, without viewers behind it."""
    with TestClient(create_app(shared), base_url=BASE_URL) as c:
        yield c

