"""What each browser sees: the camera framings, its own view toggles, the stroke-plane figure."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from viser import _messages

from app.kinematics import PRESETS, solve
from app.viewer.camera import (
    VIEW_ASPECT,
    VIEW_FOV_DEG,
    camera_view,
    mechanism_points,
    opening_view,
    tips_view,
)
from app.viewer.scene import client_visibility, placed_parts
from app.viewer.strokeplane import stroke_plane_html, unrolled


def in_view(points, position, look_at, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """(M,) whether each point is inside the frustum of a camera (viser's field of view)."""
    forward = (look_at - position) / np.linalg.norm(look_at - position)
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    upward = np.cross(right, forward)
    rel = points - position
    depth = rel @ forward
    tan_v = math.tan(math.radians(VIEW_FOV_DEG) / 2)
    return (depth > 0) & (np.abs(rel @ upward) <= tan_v * depth) & (
        np.abs(rel @ right) <= tan_v * VIEW_ASPECT * depth)


@pytest.mark.parametrize("name", list(PRESETS))
def test_the_camera_frames_the_whole_mechanism_over_its_cycle(name):
    cycle = solve(PRESETS[name], require=False)
    points = mechanism_points(cycle)
    position, look_at = camera_view(cycle)
    assert in_view(points, position, look_at).all()
    assert in_view(cycle.wing_tip_mm, position, look_at).all()       # the trail is in it
    # ... and it is not lost in the distance: the extent fills most of the view.
    depth = np.linalg.norm(look_at - position)
    extent = np.linalg.norm(points.max(axis=0) - points.min(axis=0))
    assert extent / depth > 0.5


@pytest.mark.parametrize("name", list(PRESETS))
def test_a_new_page_opens_on_the_whole_mechanism_from_the_parts_bounds(name):
    cycle = solve(PRESETS[name], require=False)
    points = mechanism_points(cycle)                       # every vertex, posed
    position, look_at = opening_view(cycle, placed_parts(cycle.design)[0])
    assert in_view(points, position, look_at).all()
    depth = np.linalg.norm(look_at - position)
    extent = np.linalg.norm(points.max(axis=0) - points.min(axis=0))
    assert extent / depth > 0.4                            # boxes: a little farther, not lost


@pytest.mark.parametrize("name", ["paper-prototype", "figure-eight", "planar-reading"])
def test_zoom_to_the_tips_looks_at_the_trails_from_close(name):
    cycle = solve(PRESETS[name])
    position, look_at = tips_view(cycle)
    trails = np.concatenate([cycle.wing_tip_mm, cycle.lever_tip_mm])
    assert in_view(trails, position, look_at).all()
    whole, centre = camera_view(cycle)
    assert np.linalg.norm(look_at - position) < 0.6 * np.linalg.norm(centre - whole)


class FakeConnection:
    def __init__(self):
        self.sent = []

    def queue_message(self, message):
        self.sent.append(message)


class FakeClient:
    def __init__(self):
        self._websock_connection = FakeConnection()
        self.flushed = 0

    def flush(self):
        self.flushed += 1


def test_a_view_toggle_goes_to_its_browser_only():
    client = FakeClient()
    client_visibility(client, ("/trails", "/mechanism/frame/wing_marker"), False)
    sent = client._websock_connection.sent
    assert [type(m) for m in sent] == [_messages.SetSceneNodeVisibilityMessage] * 2
    assert [(m.name, m.visible, m.owner) for m in sent] == [
        ("/trails", False, ""), ("/mechanism/frame/wing_marker", False, "")]
    assert client.flushed == 1


def test_the_stroke_plane_has_equal_axes_and_a_stated_magnification():
    cycle = solve(PRESETS["figure-eight"])
    html = stroke_plane_html(cycle)
    boxes = [tuple(map(float, b.split())) for b in re.findall(r'viewBox="([^"]*)"', html)]
    assert len(boxes) == 2
    (k,) = map(float, re.findall(r"w magnified ×(\d+)", html))
    assert k > 1.0
    heights = [b[3] for b in boxes]
    assert heights[1] > heights[0]
    # Each panel draws the wing tip's path (its first solid polygon): the same width, and
    # k times the height in the magnified one, as its title says; the true-shape panel has
    # equal axes (mm per pixel the same along u and w).
    wing = []
    for panel in html.split("<svg")[1:]:
        points = re.findall(r'<polygon points="([^"]*)" fill="none" stroke="#2e70de"', panel)[0]
        xy = np.array([tuple(map(float, p.split(","))) for p in points.split()])
        wing.append(np.ptp(xy, axis=0))
    assert wing[1][0] == pytest.approx(wing[0][0], rel=1e-3)
    assert wing[1][1] == pytest.approx(k * wing[0][1], rel=2e-2)
    path = unrolled(cycle)["wing"]
    assert wing[0][1] / wing[0][0] == pytest.approx(np.ptp(path.w) / np.ptp(path.u), rel=2e-2)


def test_unrolled_paths_are_the_stroke_plane_coordinates():
    cycle = solve(PRESETS["paper-prototype"])
    paths = unrolled(cycle)
    psi = np.radians(cycle.flap_deg)
    assert np.allclose(paths["wing"].u, 36.0 * (psi - 0.5 * (psi.max() + psi.min())))
    assert np.array_equal(paths["lever"].w, cycle.slides_mm[:, 2])
    assert np.ptp(paths["wing"].u) == pytest.approx(36.0 * math.radians(
        cycle.summary.flap_pp_deg), rel=1e-3)


def test_a_plain_arc_and_table_1_are_drawn_without_a_fake_magnification():
    arc = stroke_plane_html(solve(PRESETS["planar-reading"]))
    assert "magnified" not in arc and "plain arc" in arc
    table = stroke_plane_html(solve(PRESETS["table-1-literal"], require=False))
    (box,) = re.findall(r'viewBox="([^"]*)"', table)
    assert float(box.split()[3]) < 300                       # scaled to fit, not 10 m tall
