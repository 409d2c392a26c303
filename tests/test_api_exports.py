"""The export functions behind /api/export (and the viewer's download buttons)."""

from __future__ import annotations

import base64
import io
import threading

import numpy as np
import pytest
import trimesh

from app.export.files import (
    EXPORT_SAMPLES,
    _stl_name,
    mechanism_stl,
    sample_at,
    scene_stl,
)
from app.export.names import FILES
from app.export.report import CSV_DIGITS, cycle_csv
from app.export.speed_scale import trail_top_m_s
from app.kinematics import ARRAY_FIELDS, PRESETS, DesignError, solve
from app.turn_recorder import HTML_MAX_FRAMES, TRAIL_SAMPLES, TurnRecorder
from app.viewer.downloads import DOWNLOADS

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


def test_the_offline_page_is_titled_and_carries_readouts_legend_and_trail(recorder):
    design = PRESETS["figure-eight"].replace(wing_span_mm=40.0)
    page = recorder.html(design, seconds=0.5)
    assert "<title>FlapLab - figure-eight (modified)</title>" in page
    cycle = solve(design, TRAIL_SAMPLES)
    readouts = page.split('id="flaplab-readouts"', 1)[1]
    assert f"peak-to-peak {cycle.summary.flap_pp_deg:.3f} deg" in readouts
    assert "Tip trails coloured by speed" in readouts
    assert f"{trail_top_m_s(cycle):.2f} m/s" in readouts
    for tip, points in (("wing", cycle.wing_tip_mm), ("lever", cycle.lever_tip_mm)):
        trail = recorder._server.viser.scene.get_handle_by_name(f"/trails/{tip}")
        assert trail is not None and trail.points.shape == (TRAIL_SAMPLES, 2, 3)
        assert np.allclose(trail.points[:, 0], points * 1e-3, atol=1e-7)      # metres
        assert len({tuple(c) for c in trail.colors[:, 0]}) > 10               # by speed


def test_csv_numbers_have_ten_significant_digits():
    text = cycle_csv(solve(PROTOTYPE, 24))
    numbers = [field for line in text.splitlines()[1:] for field in line.split(",")]
    digits = [len(n.lstrip("-").split("e")[0].replace(".", "").lstrip("0")) for n in numbers]
    assert max(digits) == CSV_DIGITS == 10
    assert float(numbers[3]) == pytest.approx(solve(PROTOTYPE, 24).arrays()[
        list(ARRAY_FIELDS)[3]][0], rel=1e-9)


@pytest.mark.parametrize("kind", list(FILES))
def test_buttons_and_routes_name_a_file_alike(client, shared, kind):
    """The download button and GET /api/export/... give one file name for one design."""
    design = PRESETS["quick-return"].replace(crank_hz=20.0)
    shared.propose(design)
    route = {"csv": "cycle.csv", "json": "cycle.json", "html": "cycle.html",
             "stl": "mechanism.stl", "glb": "mechanism.glb"}[kind]
    query = "?crank_deg=90" if kind in ("stl", "glb") else "?seconds=0.5" if kind == "html" \
        else ""
    response = client.get(f"/api/export/{route}{query}")
    assert response.status_code == 200
    name = DOWNLOADS[kind].name(design, 90.0)
    assert response.headers["content-disposition"] == f'attachment; filename="{name}"'
    assert name.startswith("flaplab-quick-return-modified-")
