"""The Mechanisms panel without a browser: a Panel, idle while hidden, resized by its target,
its scene posed at the crank angle it is given."""

from __future__ import annotations

import importlib.util
import math
import socket

import numpy as np
import pytest
import viser

from app.comparison.text import four_bar_numbers, yoke_numbers
from app.kinematics import solve
from app.kinematics.mechanisms import FourBar, ScotchYoke
from app.rooms import Room
from app.viewer.mechanisms_tab import MechanismsPanel


def free_port() -> int:
    """A loopback port nobody listens on now (for a test's own viser server)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def panel():
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    tab = server.gui.add_tab_group().add_tab("Mechanisms")
    made = MechanismsPanel(server, tab, Room())
    yield made
    made.stop()
    server.stop()


def test_is_a_panel_and_does_nothing_while_hidden(panel):
    assert panel.name == "Mechanisms"
    for method in ("on_snapshot", "on_visible", "on_frame"):     # the Panel protocol
        assert callable(getattr(panel, method))
    if importlib.util.find_spec("app.viewer.panel"):            # once the viewer's lands
        from app.viewer.panel import Panel

        assert isinstance(panel, Panel)
    panel.set_target(25.0)
    assert panel.wait_idle(5) and panel.comparison is None      # hidden: nothing computed
    assert not panel.root.visible


def test_shown_it_catches_up_and_resizes(panel):
    panel.set_target(25.0)
    panel.on_visible(True)
    assert panel.wait_idle(60) and panel.root.visible
    assert panel.comparison.target_pp_deg == 25.0
    assert "Sized to **25.00 deg**" in panel.status.content
    reached = [r for r in panel.comparison.rows if r["reached"]]
    assert all(abs(r["flap_pp_deg"] - 25.0) < 0.01 for r in reached) and len(reached) >= 4
    panel.target.value = 500.0                  # outside the range: said, not computed
    assert "must be" in panel.status.content and panel.comparison.target_pp_deg == 25.0


def test_scene_follows_the_crank_angle(panel):
    panel.on_visible(True)
    assert panel.wait_idle(60)
    panel.on_frame(math.radians(90.0))
    cycle = panel.comparison.cycles["four-bar"]
    pose = cycle.poses["rocker"][90]
    frame = panel._frames["four-bar"]["rocker"]
    assert np.allclose(frame.position, pose[:3, 3])
    turn = 2 * math.atan2(frame.wxyz[3], frame.wxyz[0])
    assert math.isclose(turn, math.atan2(pose[1, 0], pose[0, 0]), abs_tol=1e-9)
    mu = round(float(cycle.transmission_deg[90]))
    assert panel._mu_label.text.endswith(f"transmission angle {mu} deg")


def test_teaching_notes_carry_the_laws_numbers():
    yoke = yoke_numbers(solve(ScotchYoke()))
    assert "highest at crank angle 90 deg, lowest at 270 deg, 180 deg apart" in yoke
    four = four_bar_numbers(solve(FourBar()))
    assert "extended toggle" in four and "folded" in four and "upper branch" in four


def test_look_at_the_five_points_one_browsers_camera_at_the_whole_row():
    """Each of the five row places lies within 25 deg of the view direction (inside a
    default viser camera's field of view), and the camera is above the row looking at it."""
    import contextlib
    import types

    import numpy as np

    from app.viewer.mechanisms_tab import ROW_ORIGIN, SPACING_MM, look_at_row

    camera = types.SimpleNamespace()
    client = types.SimpleNamespace(camera=camera, atomic=contextlib.nullcontext,
                                   flush=lambda: None)
    look_at_row(client)
    eye, target = np.asarray(camera.position), np.asarray(camera.look_at)
    view = (target - eye) / np.linalg.norm(target - eye)
    assert camera.up_direction == (0.0, 0.0, 1.0) and eye[2] > target[2]
    for k in range(5):
        place = np.asarray(ROW_ORIGIN) + (k * SPACING_MM, 0.0, 0.0)
        ray = (place - eye) / np.linalg.norm(place - eye)
        assert np.degrees(np.arccos(np.clip(ray @ view, -1, 1))) < 25.0, k
