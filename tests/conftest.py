"""Shared test settings (hypothesis runs the same examples every time) and API fixtures."""

import pytest
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, settings

from app.kinematics import PRESETS
from app.state import SharedDesign
from app.web import create_app

settings.register_profile(
    "default", max_examples=60, deadline=None, derandomize=True,
    suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("default")


def pytest_configure(config):
    """`solve(..., require=False)` for the shared design until the core offers it (the
    fake in failing_fake.py stands in for INTERFACES.md item 1 only while it is missing)."""
    from failing_fake import install_if_missing

    install_if_missing(pytest.MonkeyPatch())


@pytest.fixture
def shared() -> SharedDesign:
    """A fresh shared design on the paper prototype."""
    return SharedDesign(PRESETS["paper-prototype"])


@pytest.fixture
def client(shared):
    """The web app on `shared`, without a viewer behind it."""
    with TestClient(create_app(shared, viewer_port=1)) as c:
        yield c

