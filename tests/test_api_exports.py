"""The export functions behind /api/export (and the viewer's download buttons)."""

from __future__ import annotations

import base64
import io
import threading

import pytest
import trimesh

from app.export.files import (
    EXPORT_SAMPLES,
    HTML_MAX_FRAMES,
    TurnRecorder,
    _stl_name,
    mechanism_stl,
    sample_at,
    scene_stl,
)
from app.kinematics import PRESETS, DesignError

PROTOTYPE = PRESETS["paper-prototype"]


def embedded_bytes(html: str) -> int:
    data = html.split('window.__VISER_EMBED_DATA__="', 1)[1].split('"', 1)[0]
    return len(base64.b64decode(data))


@pytest.fixture(scope="module")
def recorder():
    r = TurnRecorder()
    yield r
    r.close()


def test_sample_at_rounds_to_the_nearest_tenth_of_a_degree():
    assert sample_at(0.0) == 0 and sample_at(90.0) == 900
    assert sample_at(359.97) == 0 and sample_at(360.0) == 0 and sample_at(-90.0) == 2700
    assert EXPORT_SAMPLES == 3600


def test_recorder_reuse_does_not_accumulate(recorder):
    sizes = [embedded_bytes(recorder.html(PROTOTYPE, seconds=0.5)) for _ in range(4)]
    # The first recording starts from an empty scene; later ones start from the previous
    # pose (a few hundred bytes), and then stay the same size.
    assert len(set(sizes[1:])) == 1 and abs(sizes[1] - sizes[0]) < 0.02 * sizes[0], sizes


def test_recordings_of_different_designs_differ(recorder):
    a = recorder.html(PROTOTYPE, seconds=0.5)
    b = recorder.html(PRESETS["figure-eight"], seconds=0.5)
    assert a != b


def test_concurrent_recordings_are_serialised(recorder):
    pages: list[str] = []
    threads = [threading.Thread(target=lambda: pages.append(recorder.html(PROTOTYPE, 0.5)))
               for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert len(pages) == 3 and all("__VISER_EMBED_DATA__" in p for p in pages)


def test_html_frames_are_bounded_and_rejections_raise(recorder):
    with pytest.raises(ValueError):
        recorder.html(PROTOTYPE, seconds=HTML_MAX_FRAMES, fps=30)
    with pytest.raises(DesignError):
        recorder.html(PRESETS["table-1-literal"])


def test_stl_names_survive_the_format():
    assert _stl_name("c1_sleeve") == "c1_sleeve"
    names = ["solid part", "vertex/normal", "EndSolid", "plain"]
    scene = trimesh.Scene()
    for i, name in enumerate(names):
        scene.add_geometry(trimesh.creation.box((1.0, 1.0, 1.0 + i)), node_name=name,
                           geom_name=name)
    loaded = trimesh.load(io.BytesIO(scene_stl(scene)), file_type="stl")
    assert sorted(loaded.geometry) == sorted(_stl_name(n) for n in names)
    assert all(m.is_watertight for m in loaded.geometry.values())


def test_stl_of_every_accepted_preset_loads_back(recorder):
    for name, design in PRESETS.items():
        try:
            data = mechanism_stl(design, 30.0)
        except DesignError:
            assert name == "table-1-literal"
            continue
        scene = trimesh.load(io.BytesIO(data), file_type="stl")
        assert all(m.is_watertight for m in scene.geometry.values()), name
