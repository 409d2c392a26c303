"""Headless GUI wiring: assign widget values in Python, check what the viewer then shows.

Each test starts a viewer (its own private viser server); no browser is involved (see
tests/browser).
"""

from __future__ import annotations

import os
import socket
import stat
import threading

import numpy as np
import pytest
from web_helpers import visiting, wait_for

from app.kinematics import PRESETS, solve
from app.meshes import part_meshes
from app.rooms import Room
from app.viewer import start_viewer
from app.viewer.plots import PLOTS
from app.viewer.scene import instance_color, pose_table, trail_samples, trail_segments


def _expected(viewer, **changes):
    return solve(PRESETS["paper-prototype"].replace(**changes), viewer.room.samples)


def _plot(viewer, key):
    return viewer.gui.plots[key].data


def test_listens_on_a_private_unix_socket_only(viewer):
    assert stat.S_ISSOCK(os.stat(viewer.address).st_mode)
    with socket.socket(socket.AF_UNIX) as sock:
        sock.connect(viewer.address)


def test_start_shows_the_shared_design(viewer):
    cycle = viewer.room.snapshot.cycle
    assert np.allclose(_plot(viewer, "flap")[1], cycle.flap_deg)
    assert f"{cycle.summary.flap_pp_deg:.2f}°" in viewer.gui.readouts.content
    assert viewer.gui.params["crank_radius_mm"].value == pytest.approx(1.5)


def test_geometry_slider_updates_plots_trail_readouts_and_meshes(viewer):
    disc = viewer.scene.meshes[("crank", "cylinder-48")]
    before = disc.batched_scales.copy()
    viewer.gui.params["crank_radius_mm"].value = 2.0
    expected = _expected(viewer, crank_radius_mm=2.0)
    assert viewer.room.design.crank_radius_mm == 2.0
    assert viewer.generation == viewer.room.snapshot.generation == 1
    for key, spec in PLOTS.items():
        for got, want in zip(_plot(viewer, key), spec.data(expected)):
            assert np.allclose(got, want), key
    every = trail_samples(expected.samples)
    assert np.allclose(viewer.scene.trails["wing"].points,
                       trail_segments(expected.wing_tip_mm[every]), atol=1e-4)
    assert np.allclose(viewer.scene.trails["lever"].points,
                       trail_segments(expected.lever_tip_mm[every]), atol=1e-4)
    s = expected.summary
    text = viewer.gui.readouts.content
    assert f"{s.flap_pp_deg:.2f}°" in text and f"{s.wing_tip_speed_max_m_s:.3f} m/s" in text
    assert s.flap_pp_deg > 20.0      # 2 asin(2 / 9.6177): the swing really grew
    disc_piece = part_meshes(expected.design)["crank"].solid.pieces[0]     # the crank disc
    assert np.allclose(disc.batched_scales[0], disc_piece.scale, atol=1e-6)
    assert disc.batched_scales[0, 0] == pytest.approx(2.0 + 1.0) != before[0, 0]


def test_frequency_slider_rescales_time_but_keeps_the_meshes(viewer):
    placed = {key: (h.batched_positions.copy(), h.batched_wxyzs.copy(), h.batched_scales.copy())
              for key, h in viewer.scene.meshes.items()}
    viewer.gui.params["crank_hz"].value = 19.0
    expected = _expected(viewer, crank_hz=19.0)
    time_ms, speed = _plot(viewer, "tip_speed")[:2]
    assert time_ms[-1] == pytest.approx(1e3 * expected.time_s[-1])
    assert speed.max() == pytest.approx(expected.summary.wing_tip_speed_max_m_s)
    assert "19 Hz" in viewer.gui.speed_note.content
    for key, arrays in placed.items():
        h = viewer.scene.meshes[key]
        for got, want in zip((h.batched_positions, h.batched_wxyzs, h.batched_scales), arrays):
            assert np.array_equal(got, want), key


def test_a_design_that_cannot_turn_is_refused_and_its_slider_snaps_back(viewer):
    viewer.gui.params["twist_c1_c2_deg"].value = 45.0     # accepted
    flap_before = _plot(viewer, "flap")[1].copy()
    readouts_before = viewer.gui.readouts.content
    viewer.gui.params["twist_c2_c3_deg"].value = 45.0     # now c2 cannot bridge c1 and c3
    assert viewer.room.design.twist_c2_c3_deg == 90.0
    assert viewer.generation == 1
    status = viewer.gui.status.content
    assert "Refused: c2-c3 angle 45 deg" in status and "last valid design" in status
    assert viewer.gui.params["twist_c2_c3_deg"].value == 90.0      # back at once
    assert np.array_equal(_plot(viewer, "flap")[1], flap_before)
    assert viewer.gui.readouts.content == readouts_before
    # The note stays until the next change, which clears it.
    viewer.gui.params["wing_span_mm"].value = 40.0
    assert "Refused" not in viewer.gui.status.content


def test_a_stroke_beyond_the_limit_is_shown_moving_with_the_joint_in_red(viewer):
    viewer.gui.params["crank_radius_mm"].value = 4.9
    snap = viewer.room.snapshot
    assert snap.design.crank_radius_mm == 4.9 and viewer.generation == 1
    (failure,) = snap.cycle.failures
    assert failure.reason == "stroke-exceeded"
    assert "cannot flap" in viewer.gui.status.content
    assert viewer.failure.joints == (failure.joint,)
    assert _sleeve_colors(viewer, failure.joint) == {tuple(instance_color((214, 30, 40)))}
    assert np.allclose(_plot(viewer, "flap")[1], snap.cycle.flap_deg)
    viewer.gui.params["crank_radius_mm"].value = 1.5
    assert viewer.failure.joints == ()
    assert tuple(instance_color((214, 30, 40))) not in _sleeve_colors(viewer, failure.joint)


def test_a_drag_through_failing_designs_moves_the_marks_in_place(viewer):
    from app.viewer.failures import travel_segments

    viewer.gui.params["crank_radius_mm"].value = 3.0
    (joint,) = viewer.failure.joints
    nodes = list(viewer.failure._nodes)
    viewer.gui.params["crank_radius_mm"].value = 4.0
    cycle = viewer.room.snapshot.cycle
    assert viewer.failure.joints == (joint,) and viewer.failure._nodes == nodes   # no new node
    travel, stops = travel_segments(cycle, joint)
    assert np.allclose(nodes[0].points, travel, atol=1e-4)
    assert np.allclose(nodes[1].points, stops, atol=1e-4)
    stroke = np.ptp(cycle.slides_mm[:, ("c1", "c2", "c3").index(joint)])
    assert f"needs {stroke:.2f} mm" in nodes[2].text


def _sleeve_colors(viewer, joint: str) -> set[tuple[int, ...]]:
    """The colours of every mesh of a joint's sleeve."""
    return {tuple(np.asarray(h.batched_colors).reshape(-1, 3)[0])
            for (name, _), h in viewer.scene.meshes.items() if name == f"{joint}_sleeve"}


def test_external_change_updates_every_widget_without_echo(viewer):
    viewer.room.propose(PRESETS["figure-eight"], source="api")
    assert viewer.room.snapshot.generation == 1     # widget echoes proposed nothing new
    assert viewer.gui.params["hinge_offset_mm"].value == pytest.approx(2.0)
    assert viewer.gui.params["c2_offset_mm"].value == pytest.approx(0.0)
    assert "figure-eight" in viewer.gui.readouts.content
    assert np.allclose(_plot(viewer, "flap")[1], viewer.room.snapshot.cycle.flap_deg)


def test_table_1_preset_animates_its_frame_shuttling_with_its_lesson(viewer):
    viewer.gui.preset.value = "table-1-literal"
    snap = viewer.room.snapshot
    assert snap.design == PRESETS["table-1-literal"]
    assert viewer.gui.params["reading"].value == "table-1"
    assert viewer.gui.preset.value == "table-1-literal"
    assert snap.cycle.failures[0].reason == "no-flapping"     # first: what locks it
    assert "cannot flap" in viewer.gui.status.content
    assert "Table 1 taken literally cannot flap" in viewer.gui.lesson.content
    frame = snap.cycle.poses["frame"]
    assert np.allclose(frame[:, :3, :3], np.eye(3), atol=1e-9)        # it never turns
    assert np.ptp(frame[:, :3, 3], axis=0).max() > 1.0                 # it shuttles
    viewer.gui.preset.value = "paper-prototype"
    assert viewer.gui.lesson.content.startswith("**Perpendicular hinge")


def test_planar_reading_warns_and_disables_unused_sliders(viewer):
    viewer.gui.preset.value = "planar-reading"
    assert viewer.room.design.reading == "planar"
    assert viewer.gui.params["reading"].value == "planar"
    assert viewer.gui.params["hinge_angle_deg"].disabled
    assert not viewer.gui.params["crank_radius_mm"].disabled
    assert "idle freedom" in viewer.gui.status.content
    assert "idle slide" in viewer.gui.lesson.content


def test_branch_dropdown_maps_to_the_design(viewer):
    viewer.gui.params["branch"].value = "-1"
    assert viewer.room.design.branch == -1


def test_concurrent_proposals_end_on_the_newest_design(viewer):
    values = np.linspace(1.0, 2.0, 12)
    threads = [threading.Thread(target=viewer.propose, args=("crank_radius_mm", float(v)))
               for v in values]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10)
    final = viewer.room.snapshot
    assert viewer.generation == final.generation
    assert np.allclose(_plot(viewer, "flap")[1], final.cycle.flap_deg)
    assert viewer.gui.params["crank_radius_mm"].value == final.design.crank_radius_mm


def test_pause_and_scrub_pose_the_bodies(viewer):
    g = viewer.gui
    assert g.crank_angle.disabled
    g.playing.value = False
    assert not g.crank_angle.disabled
    g.crank_angle.value = 90.0
    wxyz, position = pose_table(viewer.room.snapshot.cycle)["frame"]
    assert np.allclose(viewer.scene.bodies["frame"].wxyz, wxyz[90])
    assert np.allclose(viewer.scene.bodies["frame"].position, position[90])
    g.playing.value = True
    assert g.crank_angle.disabled


def test_animation_turns_the_crank_while_playing(viewer):
    viewer.gui.slowdown.value = 1.0           # 10x: 3.8 turns/s, visible within 0.2 s
    start = viewer.scene.bodies["crank"].wxyz.copy()
    with visiting(viewer):                    # without a browser the room does no work
        wait_for(lambda: not np.allclose(viewer.scene.bodies["crank"].wxyz, start),
                 what="the crank to turn", timeout=5.0)
    assert not np.allclose(viewer.scene.bodies["crank"].wxyz, start)
    assert "**10×** slower: 3.8 turns/s" in viewer.gui.speed_note.content


def test_stop_ends_the_animation_thread():
    v = start_viewer(Room(), draw_unwatched=True)
    assert v.wait_idle(30.0)
    v.stop()
    assert not v._thread.is_alive()
