"""meshes/: the committed part files are what the builder makes now, and open as the parts."""

from __future__ import annotations

import io
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from app.cli import main
from app.export.files import MESH_FILE_DECIMALS, mesh_files
from app.kinematics import PRESETS
from app.meshes import PARTS, part_meshes

ROOT = Path(__file__).resolve().parents[1]
MESHES = ROOT / "meshes"
NOT_MESHES = {"README.md", ".gitattributes"}
PROTOTYPE = PRESETS["paper-prototype"]
REGENERATE = "regenerate them with `python -m app meshes` and commit the files"


@pytest.fixture(scope="module")
def built() -> dict[str, bytes]:
    return mesh_files(PROTOTYPE)


def committed() -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in MESHES.iterdir() if p.name not in NOT_MESHES}


def load(name: str, data: bytes):
    return trimesh.load(io.BytesIO(data), file_type=Path(name).suffix[1:])


def test_committed_files_are_what_the_builder_makes_now(built):
    files = committed()
    assert sorted(files) == sorted(built), f"meshes/ holds other files than the builder's: " \
        f"{REGENERATE}"
    stale = [name for name in built if files[name] != built[name]]
    assert not stale, f"{', '.join(stale)} differ from the builder's: {REGENERATE}"


def test_one_file_of_each_kind_per_part_and_the_whole(built):
    assert set(built) == {f"{p}.{ext}" for p in [*PARTS, "mechanism"] for ext in ("stl", "glb")}


def test_the_command_writes_the_builder_files(tmp_path, capsys):
    assert main(["meshes", "--out", str(tmp_path / "out")]) == 0
    written = {p.name: p.read_bytes() for p in (tmp_path / "out").iterdir()}
    assert written == mesh_files(PROTOTYPE)
    assert "wrote 24 files" in capsys.readouterr().out


def test_preset_and_set_choose_the_design(tmp_path):
    assert main(["meshes", "--preset", "figure-eight", "--set", "frame_width_mm=2",
                 "--out", str(tmp_path)]) == 0
    design = PRESETS["figure-eight"].replace(frame_width_mm=2.0)
    assert (tmp_path / "frame.stl").read_bytes() == mesh_files(design)["frame.stl"]
    assert (tmp_path / "frame.stl").read_bytes() != mesh_files(PROTOTYPE)["frame.stl"]


def test_a_rejected_design_writes_nothing_and_says_why(tmp_path, capsys):
    assert main(["meshes", "--preset", "table-1-literal", "--out", str(tmp_path / "x")]) == 2
    assert "rejected (no-flapping)" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_the_bytes_do_not_depend_on_the_process(tmp_path, built):
    """Another interpreter, another hash seed: the same bytes (what makes the committed files
    comparable at all)."""
    env = {**os.environ, "PYTHONHASHSEED": "12345", "PYTHONPATH": str(ROOT)}
    subprocess.run([sys.executable, "-m", "app", "meshes", "--out", str(tmp_path)], env=env,
                   check=True, capture_output=True, timeout=120)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == built


@pytest.mark.parametrize("name", list(PARTS))
def test_part_files_are_the_parts_in_mm_and_m(built, name):
    part = part_meshes(PROTOTYPE)[name]
    stl = load(f"{name}.stl", built[f"{name}.stl"])
    assert stl.is_volume and len(stl.faces) == len(part.faces)
    # Binary STL stores float32: within 1e-6 mm of the builder's vertices.
    assert np.allclose(stl.bounds, part.mesh.bounds, atol=1e-5)
    glb = load(f"{name}.glb", built[f"{name}.glb"])
    assert list(glb.geometry) == [name]
    mesh = glb.geometry[name]
    assert np.allclose(mesh.vertices * 1e3, np.round(part.vertices, MESH_FILE_DECIMALS),
                       atol=1e-4)
    assert tuple(mesh.visual.main_color[:3]) == part.color


def test_the_whole_names_every_part_in_place(built):
    stl = load("mechanism.stl", built["mechanism.stl"])
    assert list(stl.geometry) == list(PARTS)
    glb = load("mechanism.glb", built["mechanism.glb"])
    assert sorted(glb.geometry) == sorted(PARTS)
    parts = part_meshes(PROTOTYPE)
    for name in PARTS:
        assert np.allclose(stl.geometry[name].bounds, parts[name].mesh.bounds, atol=1e-6)
    assert np.allclose(glb.bounds * 1e3, stl.bounds, atol=1e-3)
