"""Part meshes: closed solids, sized from the design, riding correctly on the solved poses."""

from __future__ import annotations

import io

import numpy as np
import pytest
import trimesh

from app import meshes
from app import parts as sizes
from app.kinematics import PRESETS, Design, solve
from app.kinematics.geometry import reference_geometry
from app.meshes import PARTS, PartMesh, mechanism_scene, part_meshes

PROTOTYPE = PRESETS["paper-prototype"]
BODIES = {"ground", "crank", "rod", "frame"}


def _line_distance(points: np.ndarray, point: np.ndarray, direction: np.ndarray) -> np.ndarray:
    rel = points - point
    return np.linalg.norm(rel - np.outer(rel @ direction, direction), axis=1)


def _posed(part: PartMesh, cycle, k: int) -> np.ndarray:
    if part.body == "ground":
        return part.mesh.vertices
    T = cycle.poses[part.body][k]
    return part.mesh.vertices @ T[:3, :3].T + T[:3, 3]


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_every_part_is_a_closed_solid(name):
    parts = part_meshes(PRESETS[name])
    assert list(parts) == list(PARTS)
    for part_name, part in parts.items():
        assert part.body in BODIES, part_name
        assert part.mesh.is_volume, part_name
        assert part.mesh.volume > 0, part_name
        assert np.isfinite(part.mesh.vertices).all(), part_name


def test_bodies_are_told_apart_by_colour():
    body_colors = {}
    for part in part_meshes(PROTOTYPE).values():
        body_colors.setdefault(part.body, set()).add(part.color)
    for body, colors in body_colors.items():
        others = set().union(*(c for b, c in body_colors.items() if b != body))
        assert not colors & others, body


def test_wing_is_span_by_chord_on_the_hinge():
    d = PROTOTYPE.replace(wing_span_mm=50.0, wing_chord_mm=12.0)
    g = reference_geometry(d)
    wing = part_meshes(d)["wing"].mesh.vertices - g.p3
    along_span = wing @ g.lever_dir
    assert along_span.max() == pytest.approx(50.0)
    assert np.ptp(wing @ g.u3) == pytest.approx(12.0)
    assert np.ptp(wing @ np.cross(g.u3, g.lever_dir)) == pytest.approx(sizes.WING_THICKNESS)


def test_crank_disc_follows_the_crank_radius():
    small = part_meshes(PROTOTYPE)["crank"].mesh
    big = part_meshes(PROTOTYPE.replace(crank_radius_mm=2.5))["crank"].mesh
    assert small.extents[0] == pytest.approx(2 * (1.5 + sizes.DISC_MARGIN), rel=1e-3)
    assert big.extents[0] == pytest.approx(2 * (2.5 + sizes.DISC_MARGIN), rel=1e-3)


def test_lever_reaches_the_lever_tip():
    d = PROTOTYPE.replace(lever_length_mm=30.0)
    g = reference_geometry(d)
    lever = part_meshes(d)["lever"].mesh.vertices - g.p3
    assert (lever @ g.lever_dir).max() == pytest.approx(30.0 + 0.8 * sizes.LEVER_WIDTH,
                                                        rel=1e-3)


def test_drive_frequency_changes_no_mesh():
    a = part_meshes(PROTOTYPE)
    b = part_meshes(PROTOTYPE.replace(crank_hz=5.0))
    for name in a:
        assert np.array_equal(a[name].mesh.vertices, b[name].mesh.vertices), name


@pytest.mark.parametrize("name", ["paper-prototype", "figure-eight", "quick-return"])
def test_sleeves_stay_on_their_axes_through_the_cycle(name):
    """Meshes built at the reference and moved by the poses keep every joint together."""
    d = PRESETS[name]
    cycle = solve(d, 36)
    parts = part_meshes(d)
    g = reference_geometry(d)
    for k in range(0, 36, 5):
        # c3: the frame's sleeve turns and slides on the fixed c3 line.
        r = _line_distance(_posed(parts["c3_sleeve"], cycle, k), g.p3, g.u3)
        assert r.min() >= sizes.SLEEVE_INNER - 1e-9 and r.max() <= sizes.SLEEVE_OUTER + 0.1
        # c1: the rod's inner rod stays inside the crank's c1 sleeve line.
        T = cycle.poses["crank"][k]
        c1_point, c1_dir = T[:3, :3] @ g.pin + T[:3, 3], T[:3, :3] @ g.u1
        rod = _line_distance(_posed(parts["c1_rod"], cycle, k), c1_point, c1_dir)
        assert rod.max() <= sizes.ROD_RADIUS + 1e-9


def test_scene_has_one_posed_node_per_part():
    cycle = solve(PROTOTYPE, 72)
    scene = mechanism_scene(PROTOTYPE, cycle, 20)
    assert set(scene.graph.nodes_geometry) == set(PARTS)
    transform, _ = scene.graph["wing"]
    assert np.allclose(transform, cycle.poses["frame"][20])
    base, _ = scene.graph["base"]
    assert np.allclose(base, np.eye(4))
    glb = io.BytesIO(scene.export(file_type="glb"))
    loaded = trimesh.load(glb, file_type="glb")
    assert len(loaded.geometry) == len(PARTS)


def test_scene_rejects_a_sample_outside_the_cycle():
    cycle = solve(PROTOTYPE, 36)
    with pytest.raises(IndexError):
        mechanism_scene(PROTOTYPE, cycle, 36)


def test_primitives_check_their_input():
    with pytest.raises(ValueError, match="profile"):
        meshes.prism(np.zeros((2, 2)), np.zeros(3), np.ones(3))
    with pytest.raises(ValueError, match="inner < outer"):
        meshes.tube(0.5, 0.4, np.zeros(3), np.ones(3))
    with pytest.raises(ValueError, match="coincide"):
        meshes.cylinder(1.0, np.ones(3), np.ones(3))
    rod = meshes.cylinder(1.0, np.zeros(3), np.array([0, 0, 2.0])).mesh()
    assert rod.is_volume and rod.volume == pytest.approx(2 * np.pi, rel=0.01)
    sleeve = meshes.tube(0.5, 1.0, np.zeros(3), np.array([0, 0, 2.0])).mesh()
    assert sleeve.is_volume and sleeve.volume == pytest.approx(2 * np.pi * 0.75, rel=0.01)


def test_default_design_builds():
    assert part_meshes(Design())["frame"].body == "frame"


def test_parts_are_shared_unit_shapes_moved_and_scaled():
    """Each piece is a unit shape (shared by every design) and a placement; what changes with
    the design is only the placement, so a viewer can send the shapes once."""
    a = part_meshes(PROTOTYPE)
    b = part_meshes(PROTOTYPE.replace(crank_radius_mm=2.5, wing_span_mm=40.0))
    for name in a:
        for pa, pb in zip(a[name].solid.pieces, b[name].solid.pieces):
            assert pa.shape is pb.shape, name
            assert not pa.shape.vertices.flags.writeable
            R = pa.rotation
            assert np.allclose(R.T @ R, np.eye(3), atol=1e-12)
            assert np.linalg.det(R) == pytest.approx(1.0)
            assert (pa.scale > 0).all()
        offsets = np.cumsum([0] + [len(p.shape.vertices) for p in a[name].solid.pieces])
        for p, o in zip(a[name].solid.pieces, offsets):
            assert np.array_equal(a[name].vertices[o:o + len(p.shape.vertices)], p.vertices)


def test_a_cylinder_is_the_unit_cylinder_scaled_to_radius_and_length():
    start, end = np.array([1.0, 2.0, 3.0]), np.array([4.0, 6.0, 3.0])     # 5 mm long
    (piece,) = meshes.cylinder(0.7, start, end).pieces
    assert np.allclose(piece.scale, [0.7, 0.7, 5.0])
    assert np.allclose(piece.position, start)
    assert np.allclose(piece.rotation[:, 2], (end - start) / 5.0)
    v = piece.vertices
    axis = (end - start) / 5.0
    radial = np.linalg.norm((v - start) - np.outer((v - start) @ axis, axis), axis=1)
    assert np.allclose(radial[:-2], 0.7) and np.allclose(radial[-2:], 0.0)
    assert np.allclose(sorted(set(np.round((v - start) @ axis, 9))), [0.0, 5.0])
