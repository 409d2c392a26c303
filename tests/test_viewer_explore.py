"""Headless wiring of the design-tool panels: share link, downloads, compare, sweep map,
synthesis, Jacobian and the review-mode hooks. Widgets are driven from Python (assigning
`.value`, running a button's callbacks) and what they show is compared with the core."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest
import trimesh
import viser
from web_helpers import SocketBrowser, wait_for

from app.export.files import mechanism_stl
from app.export.report import cycle_csv
from app.kinematics import PRESETS, DesignError, solve
from app.kinematics.analysis import jacobian_at, synthesize
from app.kinematics.sweep import sweep
from app.rooms import Room
from app.viewer import start_viewer
from app.viewer.analysis import jacobian_markdown, proposal_markdown
from app.viewer.compare import compare_markdown, differences
from app.viewer.gui import label
from app.viewer.mapview import map_html, map_rgb, marker_html
from app.viewer.panels import MAP_DEFAULT
from app.viewer.plots import PLOTS
from app.viewer.scene import GHOST_RADIUS_MM, GHOST_SIDES
from app.web import share_path

WAIT_S = 10.0
BASE = PRESETS["paper-prototype"]


class FakeClient:
    """Stands in for the browser that clicked: records the files sent to it."""

    def __init__(self):
        self.files: list[tuple[str, bytes, bool]] = []

    def send_file_download(self, name, content, save_immediately=False):
        self.files.append((name, content, save_immediately))


def click(button, client=None):
    """Run a button's callbacks as a click from `client` would."""
    for cb in button._impl.update_cb:
        cb(viser.GuiEvent(client=client, client_id=0 if client else None, target=button))


@pytest.fixture
def viewer():
    v = start_viewer(Room(), public_url="http://127.0.0.1:8000/", draw_unwatched=True)
    assert v.wait_idle(30.0)
    try:
        yield v
    finally:
        v.stop()


# ---------------------------------------------------------------- share link and downloads

def test_share_link_follows_the_design_and_is_absolute(viewer):
    link = viewer.gui.share.link
    assert link.value == "http://127.0.0.1:8000" + share_path(BASE)
    viewer.gui.params["crank_radius_mm"].value = 2.0
    assert link.value == "http://127.0.0.1:8000" + share_path(BASE.replace(crank_radius_mm=2.0))
    assert "crank_radius_mm=2.0" in link.value


def test_share_link_is_put_back_after_an_edit(viewer):
    link = viewer.gui.share.link
    want = link.value
    link.value = "something else"
    assert link.value == want


def test_share_link_without_public_url_is_the_path():
    v = start_viewer(Room(), draw_unwatched=True)
    assert v.wait_idle(30.0)
    try:
        assert v.gui.share.link.value == share_path(BASE)
    finally:
        v.stop()


def test_every_download_button_sends_its_file_to_the_client_that_clicked(viewer):
    viewer.gui.playing.value = False
    viewer.gui.crank_angle.value = 90.0
    client = FakeClient()
    for button in viewer.gui.share.downloads.values():
        click(button, client)
    names = [n for n, _, _ in client.files]
    stem = "flaplab-paper-prototype"
    assert names == [f"{stem}-cycle.csv", f"{stem}-cycle.json",
                     f"{stem}-mechanism-090.0deg.stl", f"{stem}-mechanism-090.0deg.glb",
                     f"{stem}-cycle.html"]
    assert all(now for _, _, now in client.files)
    files = {n.rsplit(".", 1)[1]: data for n, data, _ in client.files}
    cycle = viewer.room.snapshot.cycle
    assert files["csv"].decode() == cycle_csv(cycle)
    assert json.loads(files["json"])["summary"]["flap_pp_deg"] == cycle.summary.flap_pp_deg
    assert files["stl"] == mechanism_stl(cycle.design, 90.0)
    glb = trimesh.load(io.BytesIO(files["glb"]), file_type="glb")
    assert len(glb.geometry) >= 8
    assert b"<html" in files["html"][:2000].lower()


def test_a_download_without_a_browser_sends_nothing(viewer):
    click(viewer.gui.share.downloads["csv"])      # e.g. assigned from Python: no client


# ---------------------------------------------------------------- compare

def test_pin_then_change_shows_differences_overlays_and_the_ghost(viewer):
    g = viewer.gui
    click(g.compare.pin)
    reference = viewer.room.snapshot.cycle
    assert not g.compare.clear.disabled
    g.params["crank_radius_mm"].value = 2.0
    current = viewer.room.snapshot.cycle
    assert g.compare.diffs.content == compare_markdown(current, reference)
    diff = differences(current, solve(BASE, viewer.room.samples))
    assert f"**{diff['flap peak-to-peak']:+.2f}**°" in g.compare.diffs.content
    assert f"**{diff['max wing-tip speed']:+.3f}** m/s" in g.compare.diffs.content
    flap = g.plots["flap"]
    assert [s["label"] for s in flap.series] == ["crank (deg)", "flap angle (deg)",
                                                 "ref flap angle (deg)"]
    assert np.allclose(flap.data[1], current.flap_deg)
    assert np.allclose(flap.data[2], reference.flap_deg)
    ghost = viewer.scene.ghosts["wing"]
    assert ghost.visible and ghost.opacity < 1.0
    rings = ghost.vertices.reshape(reference.samples, GHOST_SIDES, 3)
    assert np.allclose(rings.mean(axis=1), reference.wing_tip_mm, atol=1e-3)
    radius = np.linalg.norm(rings - reference.wing_tip_mm[:, None], axis=2)
    assert np.allclose(radius, GHOST_RADIUS_MM["wing"], atol=1e-3)


def test_reference_overlay_at_another_frequency_spans_the_longer_period(viewer):
    click(viewer.gui.compare.pin)
    viewer.gui.params["crank_hz"].value = 19.0          # twice the period
    x = viewer.gui.plots["tip_speed"].data[0]
    assert x[-1] > 1e3 / 38.0                          # beyond the reference's one cycle
    assert len(viewer.gui.plots["tip_speed"].data) == len(PLOTS["tip_speed"].series) + 1


def test_clear_reference_removes_overlays_and_ghost(viewer):
    g = viewer.gui
    click(g.compare.pin)
    click(g.compare.clear)
    assert viewer.reference is None and g.compare.clear.disabled
    assert len(g.plots["slides"].data) == len(PLOTS["slides"].series)
    assert viewer.scene.ghosts == {}
    assert "No reference pinned" in g.compare.diffs.content


# ---------------------------------------------------------------- sweep map

def _set_map(viewer, x="crank_radius_mm", y="hinge_angle_deg", x_range=(0.5, 3.0),
             y_range=(60.0, 90.0), cells=(12, 9)):
    m = viewer.gui.map
    m.x.param.value, m.y.param.value = label(x), label(y)
    m.x.low.value, m.x.high.value = x_range
    m.y.low.value, m.y.high.value = y_range
    m.x.cells.value, m.y.cells.value = cells


def test_compute_map_shows_the_sweep_of_the_shared_design(viewer):
    _set_map(viewer)
    click(viewer.gui.map.compute)
    assert viewer.map_panel.job.wait_idle(WAIT_S)
    want = sweep(BASE, "crank_radius_mm", np.linspace(0.5, 3.0, 12), "hinge_angle_deg",
                 np.linspace(60.0, 90.0, 9))
    got = viewer.map_panel.map
    assert np.allclose(got.flap_pp_deg, want.flap_pp_deg, equal_nan=True)
    assert np.array_equal(got.reason, want.reason)
    assert viewer.gui.map.progress.value == 100.0
    assert viewer.gui.map.status.content.startswith(f"Done: {12 * 9} designs")
    m = viewer.gui.map
    pick = m.pick._impl.uuid
    grid = viewer.map_panel.request.grid
    assert m.figure.content == map_html(want, "flap_pp_deg", label, grid, pick)
    assert m.marker.content == marker_html(want, BASE, label, pick, live=True)
    assert np.array_equal(map_rgb(got, "flap_pp_deg"), map_rgb(want, "flap_pp_deg"))


def test_map_colour_choice_redraws_without_recomputing(viewer):
    _set_map(viewer)
    click(viewer.gui.map.compute)
    assert viewer.map_panel.job.wait_idle(WAIT_S)
    serial = viewer.map_panel.job.serial
    viewer.gui.map.quantity.value = "max wing-tip speed"
    assert viewer.map_panel.job.serial == serial
    assert "max wing-tip speed of accepted designs" in viewer.gui.map.figure.content


def test_the_ring_follows_the_design_across_the_map(viewer):
    _set_map(viewer)
    click(viewer.gui.map.compute)
    assert viewer.map_panel.job.wait_idle(WAIT_S)
    figure = viewer.gui.map.figure.content
    serial = viewer.map_panel.job.serial
    viewer.gui.params["crank_radius_mm"].value = 2.0          # an axis of the map
    m = viewer.gui.map
    want = marker_html(viewer.map_panel.map, viewer.room.design, label, m.pick._impl.uuid,
                       live=True)
    assert m.marker.content == want and "left:" in want
    assert "changed since" not in want
    assert m.figure.content == figure                         # the map is not resent
    assert viewer.map_panel.job.serial == serial              # nor recomputed


def test_picking_a_parameter_resets_its_range(viewer):
    m = viewer.gui.map
    m.x.param.value = label("hinge_angle_deg")
    assert (m.x.low.value, m.x.high.value, m.x.low.max) == (0.0, 90.0, 90.0)


@pytest.mark.parametrize("change, message", [
    (dict(y="crank_radius_mm"), "two different parameters"),
    (dict(x_range=(3.0, 1.0)), "from a lower to a higher value"),
])
def test_bad_map_requests_say_why_and_compute_nothing(viewer, change, message):
    _set_map(viewer, **change)
    click(viewer.gui.map.compute)
    assert message in viewer.gui.map.status.content
    assert viewer.map_panel.job.serial == 0


def test_a_new_map_request_supersedes_the_running_one(viewer):
    _set_map(viewer, cells=(200, 200))
    click(viewer.gui.map.compute)
    _set_map(viewer, cells=(5, 4))
    click(viewer.gui.map.compute)
    assert viewer.map_panel.job.wait_idle(WAIT_S)
    assert viewer.map_panel.map.reason.shape == (4, 5)


# ---------------------------------------------------------------- synthesis

def test_propose_shows_what_synthesize_gives_and_apply_makes_it_shared(viewer):
    s = viewer.gui.synthesis
    s.target.value = 22.0
    click(s.propose)
    want = synthesize(BASE, 22.0, "rod_length_mm")
    assert viewer.synthesis.proposal == want
    assert s.result.content == proposal_markdown(want, BASE.rod_length_mm, "rod length")
    assert not s.apply.disabled
    click(s.apply)
    assert viewer.room.design == want.design
    assert viewer.room.snapshot.cycle.summary.flap_pp_deg == pytest.approx(22.0, abs=1e-6)
    assert s.apply.disabled and "Applied" in s.result.content


def test_propose_crank_radius_with_a_hinge_angle(viewer):
    s = viewer.gui.synthesis
    s.target.value, s.parameter.value = 15.0, label("crank_radius_mm")
    s.set_hinge.value, s.hinge.value = True, 80.0
    click(s.propose)
    want = synthesize(BASE, 15.0, "crank_radius_mm", hinge_angle_deg=80.0)
    assert viewer.synthesis.proposal == want
    assert f"{want.value:.4f} mm" in s.result.content


def test_an_unreachable_target_shows_the_reason(viewer):
    s = viewer.gui.synthesis
    s.target.value = 170.0
    click(s.propose)
    with pytest.raises(DesignError) as err:
        synthesize(BASE, 170.0, "rod_length_mm")
    assert s.result.content == f"**Cannot ({err.value.reason})**: {err.value.message}"
    assert s.apply.disabled


def test_a_proposal_goes_stale_when_the_design_changes(viewer):
    s = viewer.gui.synthesis
    click(s.propose)
    viewer.gui.params["wing_span_mm"].value = 40.0
    assert s.apply.disabled and "changed after this proposal" in s.result.content
    click(s.apply)
    assert viewer.room.design.rod_length_mm == BASE.rod_length_mm


# ---------------------------------------------------------------- Jacobian

def test_jacobian_follows_the_scrubbed_angle_and_the_design(viewer):
    viewer.gui.playing.value = False
    viewer.gui.crank_angle.value = 90.0
    assert viewer.jacobian.job.wait_idle(WAIT_S)
    assert viewer.gui.jacobian.content == jacobian_markdown(jacobian_at(BASE, 90.0))
    assert viewer.gui.jacobian.content.startswith("**Jacobian at crank angle 90°**")
    viewer.gui.params["crank_radius_mm"].value = 2.0
    assert viewer.jacobian.job.wait_idle(WAIT_S)
    report = jacobian_at(viewer.room.design, 90.0)
    assert viewer.gui.jacobian.content == jacobian_markdown(report)
    assert f"{report.velocity_ratio:+.4f}" in viewer.gui.jacobian.content
    assert f"{report.manipulability:.4g}" in viewer.gui.jacobian.content


def test_jacobian_is_not_recomputed_every_frame(viewer):
    with SocketBrowser(viewer.address):             # a page: the animation runs only for one
        wait_for(lambda: viewer.server.get_clients(), what="the page to connect")
        viewer.gui.slowdown.value = 1.0             # 10x slower: 3.8 turns/s
        job = viewer.jacobian.job                   # each frame asks it (a rest request)
        start = job.serial
        # what was asked before it played (the tab shown) is done or superseded by 5 frames
        wait_for(lambda: job.serial >= start + 5, what="5 frames of animation")
        evaluations, start = viewer.jacobian.evaluations, job.serial
        wait_for(lambda: job.serial >= start + 15, what="15 more frames of animation")
        assert viewer.jacobian.evaluations == evaluations
        viewer.gui.playing.value = False            # at rest: evaluated once, at its angle
        wait_for(lambda: viewer.jacobian.evaluations == evaluations + 1,
                 what="the Jacobian at the paused angle")
        assert viewer.jacobian.job.wait_idle(WAIT_S)
        angle = f"crank angle {viewer.crank_deg():.0f}°"
        assert angle in viewer.gui.jacobian.content


# ---------------------------------------------------------------- review-mode hooks

def test_gui_state_gives_every_input_its_value(viewer):
    m = viewer.gui.map
    assert viewer.gui_state(m.x.cells._impl.uuid) == {"value": MAP_DEFAULT[2]}
    radius = viewer.gui.params["crank_radius_mm"]
    assert viewer.gui_state(radius._impl.uuid) == {"value": BASE.crank_radius_mm}
    assert viewer.gui_state(m.compute._impl.uuid) is None          # a button
    assert viewer.gui_state("no-such-element") is None
