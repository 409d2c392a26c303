"""The 3D scene on a geometry change: pieces are moved and scaled, never rebuilt, and the
posed scene is still exactly the parts `app.meshes` builds (the STL/GLB exports' parts).

Headless: the viewer's own handles are read back (what viser stores is what it sends).
"""

from __future__ import annotations

import contextlib

import numpy as np
import pytest
import viser.transforms as tf
from hypothesis import HealthCheck, event, given, reject, settings
from hypothesis import strategies as st

from app.kinematics import PRESETS, DesignError, solve
from app.kinematics.design import parameter_range
from app.meshes import mechanism_scene, part_meshes
from app.rooms import Room
from app.viewer import start_viewer
from app.viewer.scene import TRAIL_SEGMENTS, instance_color, trail_samples, trail_segments

BASE = PRESETS["paper-prototype"]
TOL_MM = 1e-4          # viser stores placements as float32


@pytest.fixture(scope="module")
def viewer():
    v = start_viewer(Room(), draw_unwatched=True)
    assert v.wait_idle(30.0)
    v.gui.playing.value = False
    try:
        yield v
    finally:
        v.stop()


@pytest.fixture(autouse=True)
def back_to_base(viewer):
    yield
    viewer.room.try_propose(BASE, source="test")


def _scene_vertices(viewer, name: str) -> np.ndarray:
    """Ground-frame vertices (V, 3) of part `name` as the viewer shows it now: each piece is
    its node's shape, scaled, turned and moved by its instance, then by its body's frame."""
    scene = viewer.scene
    part = part_meshes(viewer.scene.cycle.design)[name]
    frame = scene.bodies[part.body]
    body_R, body_t = tf.SO3(np.asarray(frame.wxyz)).as_matrix(), np.asarray(frame.position)
    seen: dict[str, int] = {}
    out = []
    for piece in part.solid.pieces:          # the part's own order: the export's vertex order
        key = piece.shape.key
        i = seen.get(key, 0)
        seen[key] = i + 1
        node = scene.meshes[(name, key)]
        R = tf.SO3(node.batched_wxyzs[i].astype(float)).as_matrix()
        local = (node.vertices * node.batched_scales[i]) @ R.T + node.batched_positions[i]
        out.append(local @ body_R.T + body_t)
    for (part_name, key), node in scene.meshes.items():   # no stray instances either
        if part_name == name:
            assert len(node.batched_positions) == seen[key], (name, key)
    return np.concatenate(out)


def _assert_scene_is_the_export(viewer, sample: int) -> None:
    cycle = viewer.scene.cycle
    viewer.scene.show_sample(sample)
    exported = mechanism_scene(cycle.design, cycle, sample)
    for name in part_meshes(cycle.design):
        transform, geometry = exported.graph[name]
        mesh = exported.geometry[geometry]
        want = mesh.vertices @ transform[:3, :3].T + transform[:3, 3]
        got = _scene_vertices(viewer, name)
        assert got.shape == want.shape, name
        assert np.abs(got - want).max() < TOL_MM, name


@contextlib.contextmanager
def captured(viewer):
    """Every message the viewer queues inside the block (scene and GUI share one queue)."""
    interface = viewer.server.scene._websock_interface
    queue, sent = interface.queue_message, []

    def capture(message):
        sent.append(message)
        return queue(message)
    interface.queue_message = capture
    try:
        yield sent
    finally:
        del interface.queue_message


def _updated_props(sent) -> set[str]:
    return {k for m in sent if type(m).__name__ == "SceneNodeUpdateMessage" for k in m.updates}


def test_a_geometry_change_moves_and_scales_the_nodes_it_built_once(viewer):
    handles = dict(viewer.scene.meshes)
    shapes = {key: h.vertices.copy() for key, h in handles.items()}
    disc = viewer.scene.meshes[("crank", "cylinder-48")]
    radius_before = float(disc.batched_scales[0, 0])
    with captured(viewer) as sent:
        viewer.gui.params["crank_radius_mm"].value = 2.0
    assert viewer.room.design.crank_radius_mm == 2.0
    assert viewer.scene.meshes == handles                     # the same nodes, none re-added
    for key, h in handles.items():
        assert np.array_equal(h.vertices, shapes[key]), key   # shapes never resent
    kinds = {type(m).__name__ for m in sent}
    assert not kinds & {"MeshMessage", "BatchedMeshesMessage", "RemoveSceneNodeMessage"}
    props = _updated_props(sent)
    assert "vertices" not in props and "faces" not in props
    assert {"batched_positions", "batched_scales"} <= props
    # The crank disc is the unit 48-gon scaled past the crank pin: it grows with the radius.
    assert radius_before > 1.5
    assert disc.batched_scales[0, 0] - radius_before == pytest.approx(2.0 - 1.5)
    _assert_scene_is_the_export(viewer, 0)


def test_a_drive_change_sends_no_placement(viewer):
    with captured(viewer) as sent:
        viewer.gui.params["crank_hz"].value = 20.0
    assert viewer.room.design.crank_hz == 20.0
    assert not {p for p in _updated_props(sent) if p.startswith("batched")}


@pytest.mark.parametrize("name", ["paper-prototype", "figure-eight", "quick-return",
                                  "planar-reading"])
def test_every_preset_is_shown_as_its_exported_parts(viewer, name):
    viewer.room.propose(PRESETS[name], source="test")
    for sample in (0, 97, 250):
        _assert_scene_is_the_export(viewer, sample)


@settings(max_examples=25, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(changes=st.dictionaries(
    st.sampled_from(["crank_radius_mm", "rod_length_mm", "hinge_angle_deg", "hinge_offset_mm",
                     "frame_width_mm", "lever_length_mm", "wing_span_mm", "wing_chord_mm",
                     "stroke_limit_mm", "c2_offset_mm"]),
    st.floats(0.0, 1.0), min_size=1, max_size=3),
    sample=st.integers(0, 359))
def test_any_accepted_design_is_shown_as_its_exported_parts(viewer, changes, sample):
    """Across the design space, including parts that gain or lose pieces (the frame's arms,
    the rod link, the base's posts): the posed scene equals the exported parts."""
    values = {}
    for name, f in changes.items():
        rng = parameter_range(name)
        values[name] = rng.min + f * (rng.max - rng.min)
    try:
        design = BASE.replace(**values)
        solve(design, 36)
    except DesignError as err:
        event(f"rejected: {err.reason}")
        reject()                                # counted, so all-rejected fails the health check
    event("shown")
    viewer.room.propose(design, source="test")
    assert viewer.scene.cycle.design == design
    _assert_scene_is_the_export(viewer, sample)


def test_parts_that_lose_and_regain_pieces_follow(viewer):
    arms = ("frame", "bar")
    assert arms in viewer.scene.meshes
    narrow = BASE.replace(frame_width_mm=parameter_range("frame_width_mm").min)
    if len(part_meshes(narrow)["frame"].solid.pieces) > 1:
        pytest.fail("the narrowest frame should have no arms (test premise)")
    viewer.room.propose(narrow, source="test")
    assert arms not in viewer.scene.meshes
    _assert_scene_is_the_export(viewer, 40)
    viewer.room.propose(BASE, source="test")
    assert arms in viewer.scene.meshes
    _assert_scene_is_the_export(viewer, 40)


def test_trails_pass_through_every_other_sample(viewer):
    viewer.gui.params["crank_radius_mm"].value = 1.8
    cycle = viewer.scene.cycle
    every = trail_samples(cycle.samples)
    assert cycle.samples == 360 and every.step == 2
    points = viewer.scene.trails["wing"].points
    assert points.shape == (TRAIL_SEGMENTS, 2, 3)
    assert np.allclose(points, trail_segments(cycle.wing_tip_mm[every]), atol=1e-4)
    # Every point between two trail points is within a micrometre of their segment.
    tip = cycle.wing_tip_mm
    a, mid = tip[0::2], tip[1::2]
    b = np.roll(a, -1, axis=0)
    t = np.clip(np.einsum("ij,ij->i", mid - a, b - a) / np.einsum("ij,ij->i", b - a, b - a),
                0, 1)
    assert np.linalg.norm(a + t[:, None] * (b - a) - mid, axis=1).max() < 1e-3


def test_instance_colours_are_sent_linear_so_parts_keep_their_srgb_colour():
    assert instance_color((0, 0, 0)).tolist() == [0, 0, 0]
    assert instance_color((255, 255, 255)).tolist() == [255, 255, 255]
    assert instance_color((128, 10, 200)).tolist() == [55, 1, 147]   # sRGB -> linear, x 255
    for c in range(256):      # shown again as sRGB: close to what was asked (bytes are coarse
        lin = instance_color((c, c, c))[0] / 255.0           # in linear light near black)
        shown = 12.92 * lin if lin <= 0.0031308 else 1.055 * lin ** (1 / 2.4) - 0.055
        assert abs(255.0 * shown - c) <= (3.0 if c >= 30 else 6.0)
